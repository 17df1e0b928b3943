#pragma once
// glTF 2.0 reader (tinygltf underneath): .gltf with embedded (data URI) or external buffers and
// images, and .glb.
//
// What is read: the default scene's node tree (or every root node when the file names no scene)
// with matrix or TRS transforms baked into world-space meshes; TRIANGLES, TRIANGLE_STRIP and
// TRIANGLE_FAN primitives, indexed or not; POSITION, NORMAL (flat normals generated when absent
// or degenerate), TEXCOORD_0, TANGENT (generated from uvs for normal-mapped materials when
// absent); metallic-roughness materials with their four textures and factors,
// KHR_materials_emissive_strength; the first perspective camera met in the node tree (else a
// camera framing the bounding box); the first KHR_lights_punctual directional light (else a
// default light). Primitives with the same material are merged into one Mesh. The environment is
// a uniform radiance of 1.0 (glTF has no environment).
//
// Not read: skins, morph targets, animations, sparse accessors (an error), points and lines (an
// error), texture coordinate sets other than 0, alpha modes (everything is opaque), point and
// spot lights.
//
// Every failure (missing file, not a glTF file, out-of-range index or accessor, missing buffer
// or image, non-finite value, unsupported primitive mode, cyclic node tree) is an Error whose
// message starts with the file's path and names the offending object; nothing is read out of
// bounds, because every accessor is checked against its buffer view and buffer before use.
#include <himalaya/base/result.h>
#include <himalaya/scene/scene.h>

#include <filesystem>

namespace himalaya::scene {

// Loads a .gltf or .glb file (chosen by its contents, not its extension). The scene is
// validated and its derived data computed.
[[nodiscard]] Result<Scene> load_gltf(const std::filesystem::path& path);

}  // namespace himalaya::scene
