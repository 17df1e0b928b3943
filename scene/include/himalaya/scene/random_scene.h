#pragma once
// Procedural scenes, one per 64-bit seed (docs/random-scenes.md): an interior (a room with windows
// and a skylight) or an open ground plane; analytic spheres, boxes, tessellated shapes (torus,
// cylinder, cone, icosphere), the CC0 models of @pmndrs/assets and a few glTF 2.0 sample models of
// Debian's assimp-testmodels; diffuse, plastic, rough and smooth metal, glass (rough or smooth,
// thin or volumetric with absorption) and emissive materials; procedural textures (checker,
// stripes, value noise, Perlin noise); a CC0 HDRI (or a uniform sky), a sun (a small, very bright
// emissive disc far away), area lights and small bright emitters near glass (caustics, fireflies).
// Light intensities are normalised so that the estimated irradiance at the centre of the content is
// a per-seed target: images are neither black nor blown out at EV 0 after ACES.
//
// Determinism: every choice comes from the project's own PCG32 streams (never a std::
// distribution), so a seed makes the same choices on every platform; positions are then computed
// with <cmath>, identical on one platform and within float rounding across C libraries. The scene
// depends on the seed, the options and which asset files were found (a missing file is replaced
// by a procedural shape or a uniform sky, and the description says so).
//
// Thread safety: free functions; concurrent calls are safe.
#include <himalaya/base/result.h>
#include <himalaya/scene/scene.h>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace himalaya::scene {

struct RandomSceneOptions {
    // Folders searched for hdri/*.exr and models/*.glb; empty = asset_search_path().
    std::vector<std::filesystem::path> asset_dirs;
    // Folder of assimp-testmodels' glTF 2.0 samples (Debian's path by default); a missing folder
    // means no sample models.
    std::filesystem::path gltf_samples_dir = "/usr/share/assimp/models/glTF2";
    // false: no files at all (procedural shapes and a uniform sky only).
    bool use_assets = true;
    // Environment maps (.exr or .hdr lat-long files) the generator chooses from instead of the
    // bundled HDRIs (`himalaya dataset --env-dir`); empty = the bundled list.
    std::vector<std::filesystem::path> hdri_files;
    // At most this many textures (Set 1 holds 16 on devices without descriptor indexing); a model
    // that would exceed it keeps its geometry with an untextured material.
    uint32_t max_textures = 16;
};

// A generated scene and what the seed chose, one line per category: layout, floor/walls, each
// object with its shape and material, each light, the environment, the camera, the lighting
// normalisation.
struct RandomScene {
    Scene scene;
    std::vector<std::string> description;
};

// The folders searched for assets, in order: each entry of the environment variable
// HIMALAYA_ASSETS (':'-separated), then the build's dependency prefix baked in at configure time
// (${HIMALAYA_DEPS_PREFIX}/share/himalaya-assets, filled by scripts/setup).
[[nodiscard]] std::vector<std::filesystem::path> asset_search_path();

// The first existing `relative` file under `dirs` (asset_search_path() when empty), if any.
[[nodiscard]] std::optional<std::filesystem::path> find_asset(std::string_view relative,
                                                              const std::vector<std::filesystem::path>& dirs = {});

// Builds the scene of `seed`: validated, derived data computed. Fails only when a chosen asset
// file exists but cannot be read (the message names it).
[[nodiscard]] Result<RandomScene> generate_random_scene(uint64_t seed, const RandomSceneOptions& options = {});

// generate_random_scene() without the description.
[[nodiscard]] Result<Scene> make_random_scene(uint64_t seed, const RandomSceneOptions& options = {});

// "random:SEED" names: nullopt when `name` does not start with "random:", the seed when SEED is a
// decimal integer in [0, 2^64), else kInvalidArgument with one line naming the bad input.
[[nodiscard]] Result<std::optional<uint64_t>> parse_random_scene_name(std::string_view name);

}  // namespace himalaya::scene
