#pragma once
// Internal helpers that build triangle meshes (built-in and random scenes): orientation-checked
// triangles and planar quads.
#include <himalaya/scene/scene.h>

#include <array>

namespace himalaya::scene::detail {

// Appends triangle (i0, i1, i2) of `mesh`, reversing it if needed so that its geometric normal
// has a positive component along `facing`.
void push_facing(Mesh& mesh, uint32_t i0, uint32_t i1, uint32_t i2, const glm::vec3& facing);

// A planar quad a-b-c-d (in order around its edge) whose front faces the point `toward`; uv runs
// (0, 0), (1, 0), (1, 1), (0, 1) over the corners, scaled by `uv_scale`.
void add_quad(Mesh& mesh, const std::array<glm::vec3, 4>& corners, const glm::vec3& toward,
              glm::vec2 uv_scale = glm::vec2(1.0f));

}  // namespace himalaya::scene::detail
