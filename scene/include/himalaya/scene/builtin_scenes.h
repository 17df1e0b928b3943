#pragma once
// Scenes built into Himalaya, needing no files: the Cornell box and the white furnace.
#include <himalaya/scene/scene.h>

#include <span>
#include <string_view>

namespace himalaya::scene {

// The Cornell box from the Cornell University measured data set, in millimetres: floor, ceiling,
// back wall, red left wall (x ≈ 556), green right wall (x = 0), short and tall blocks, and the
// 130 × 105 mm area light 0.1 mm below the ceiling (y = 548.7) facing down with emission
// (17, 12, 4). Reflectances: white (0.725, 0.71, 0.68), red (0.63, 0.065, 0.05), green (0.14,
// 0.45, 0.091). Camera at (278, 273, -800) looking at (278, 273, 0), up +y, vertical field of
// view 2 atan(12.5 / 35) ≈ 39.31° (35 mm lens, 25 mm film). Black environment. The raster
// path's directional light shines from above.
[[nodiscard]] Scene make_cornell_box_scene();

// White furnace: an analytic Lambertian sphere (radius 1, albedo 0.5) at the origin, with a
// tessellated stand-in mesh for the raster path, inside a uniform environment of radiance 1.0.
// Camera at (0, 0, 4) looking at the origin, vertical field of view 40°. The directional light
// has intensity 0, so the raster path also sees only the environment.
[[nodiscard]] Scene make_furnace_scene();

// Names accepted by make_builtin_scene() and load_scene(): "cornell", "furnace".
[[nodiscard]] std::span<const std::string_view> builtin_scene_names();

// The built-in scene of that name, or kNotFound listing the names.
[[nodiscard]] Result<Scene> make_builtin_scene(std::string_view name);

// A UV sphere around `sphere` (rings × 2 rings segments; rings >= 2), outward normals, uv =
// (longitude, latitude) in [0, 1]; its analytic_sphere is set to `sphere_index`.
[[nodiscard]] Mesh tessellate_sphere(const Sphere& sphere, int32_t sphere_index, uint32_t rings = 48);

}  // namespace himalaya::scene
