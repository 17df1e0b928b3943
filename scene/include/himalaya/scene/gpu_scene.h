#pragma once
// The scene as the compute-shader path tracer reads it: flat std430 arrays mirrored field by
// field in shaders/common/scene.glsl (static_asserts below pin sizes and offsets).
//
// Buffers, all `layout(set = 3, binding = N, std430) readonly buffer` (set overridable with
// HIMALAYA_SCENE_SET in GLSL):
//   binding 0  GpuBvhNode[]             BVH, flattened depth first, root = node 0
//   binding 1  GpuTriangle[]            positions (v0, e1, e2), material, emitter index
//   binding 2  GpuMaterial[]            materials
//   binding 3  GpuEmissiveTriangle[]    emitters with their selection CDF (next-event estimation)
//   binding 4  GpuSphere[]              analytic spheres
//   binding 5  GpuSceneHeader           counts, bounds, ray offset, environment
//   binding 6  GpuTriangleAttributes[]  per-vertex normals, tangents, uvs (same index as binding 1)
//   binding 7  float[]                  environment map texels, RGB, row-major, row 0 at the top
//   binding 8  uint[]                   its per-row alias tables (EnvironmentAliasEntry, 3 words each)
//   binding 9  uint[]                   its alias table over rows (EnvironmentDistribution)
// Triangle data is split into binding 1 (what traversal touches) and binding 6 (read once per
// closest hit) so the traversal loop streams 48-byte triangles.
//
// Units and conventions: positions in scene units, world space; triangles in BVH leaf order
// (GpuScene::triangle_source maps back to Scene::traced_triangles()); geometric normal =
// normalize(cross(e1, e2)); shading normals unit, not flipped towards the ray; surfaces are
// two-sided, emitters emit on the geometric-normal side only; radiance linear RGB.
#include <himalaya/base/result.h>
#include <himalaya/scene/scene.h>

#include <glm/glm.hpp>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace himalaya::scene {

inline constexpr uint32_t kGpuInvalidIndex = 0xffffffffu;

// Descriptor set and bindings of the scene buffers (GLSL: HIMALAYA_SCENE_SET, SCENE_BINDING_*).
inline constexpr uint32_t kGpuSceneSet = 3;
enum class GpuSceneBinding : uint32_t {
    kNodes = 0,
    kTriangles = 1,
    kMaterials = 2,
    kEmissive = 3,
    kSpheres = 4,
    kHeader = 5,
    kTriangleAttributes = 6,
    kEnvironmentTexels = 7,
    kEnvironmentConditional = 8,
    kEnvironmentMarginal = 9,
};
inline constexpr uint32_t kGpuSceneBindingCount = 10;

// GpuSceneHeader::env_flags
inline constexpr uint32_t kGpuEnvHasMap = 1u;      // the environment is the map (else `environment_radiance`)
inline constexpr uint32_t kGpuEnvSampleable = 2u;  // the map has light: next-event estimation may sample it

struct alignas(16) GpuSceneHeader {
    uint32_t node_count = 0;  // 0: no triangles, every BVH query misses
    uint32_t triangle_count = 0;
    uint32_t material_count = 0;
    uint32_t emissive_count = 0;
    uint32_t sphere_count = 0;
    uint32_t texture_count = 0;  // Scene::textures; material texture indices are below this
    uint32_t bvh_depth = 0;      // <= kBvhMaxDepth
    uint32_t reserved = 0;
    glm::vec3 bounds_min{0.0f};
    // Suggested offset of secondary-ray origins along the geometric normal: 1e-5 × the largest
    // absolute coordinate of the scene bounds, at least 1e-6 (scale-aware: mm or m both work).
    float ray_epsilon = 1e-4f;
    glm::vec3 bounds_max{0.0f};
    float emissive_power = 0.0f;           // sum of GpuEmissiveTriangle power (0: no emitters)
    glm::vec4 environment_radiance{0.0f};  // rgb uniform radiance, a = 0
    uint32_t env_width = 0;                // map size (0 without a map)
    uint32_t env_height = 0;
    float env_rotation_cos = 1.0f;  // Environment::rotation_degrees as cos / sin
    float env_rotation_sin = 0.0f;
    float env_intensity = 1.0f;
    uint32_t env_flags = 0;  // kGpuEnvHasMap | kGpuEnvSampleable
    uint32_t flags = 0;      // kGpuSceneHasShadowTransparent
    uint32_t env_reserved = 0;
};
static_assert(sizeof(GpuSceneHeader) == 112);
static_assert(offsetof(GpuSceneHeader, env_width) == 80);
static_assert(offsetof(GpuSceneHeader, env_intensity) == 96);
static_assert(offsetof(GpuSceneHeader, bounds_min) == 32);
static_assert(offsetof(GpuSceneHeader, ray_epsilon) == 44);
static_assert(offsetof(GpuSceneHeader, bounds_max) == 48);
static_assert(offsetof(GpuSceneHeader, emissive_power) == 60);
static_assert(offsetof(GpuSceneHeader, environment_radiance) == 64);

// Interior node: count = 0, left child = this index + 1, right child = first.
// Leaf: count in 1..4 triangles starting at index first of the triangle buffers.
struct alignas(16) GpuBvhNode {
    glm::vec3 bounds_min{0.0f};
    uint32_t first = 0;
    glm::vec3 bounds_max{0.0f};
    uint32_t count = 0;
};
static_assert(sizeof(GpuBvhNode) == 32);
static_assert(offsetof(GpuBvhNode, first) == 12);
static_assert(offsetof(GpuBvhNode, bounds_max) == 16);
static_assert(offsetof(GpuBvhNode, count) == 28);

// Vertices are v0, v0 + e1, v0 + e2 (e1 = v1 - v0, e2 = v2 - v0 computed in float on the CPU,
// exactly as intersect_triangle() does, so CPU and GPU agree bit for bit on the edges).
struct alignas(16) GpuTriangle {
    glm::vec3 v0{0.0f};
    uint32_t material = 0;  // index into the material buffer
    glm::vec3 e1{0.0f};
    uint32_t emissive = kGpuInvalidIndex;  // index into the emissive buffer, or kGpuInvalidIndex
    glm::vec3 e2{0.0f};
    uint32_t flags = 0;  // kGpuTriangleHasTangents
};
inline constexpr uint32_t kGpuTriangleHasTangents = 1u;
static_assert(sizeof(GpuTriangle) == 48);
static_assert(offsetof(GpuTriangle, e1) == 16);
static_assert(offsetof(GpuTriangle, emissive) == 28);
static_assert(offsetof(GpuTriangle, e2) == 32);
static_assert(offsetof(GpuTriangle, flags) == 44);

// Per-vertex shading data of triangle i (same index as GpuTriangle i); vertex k is v0, v1, v2.
struct alignas(16) GpuTriangleAttributes {
    glm::vec4 normal[3]{};   // xyz unit shading normal, w = 0
    glm::vec4 tangent[3]{};  // xyz unit tangent, w = bitangent sign; all 0 without tangents
    glm::vec2 uv[3]{};
    glm::vec2 padding{0.0f};
};
static_assert(sizeof(GpuTriangleAttributes) == 128);
static_assert(offsetof(GpuTriangleAttributes, tangent) == 48);
static_assert(offsetof(GpuTriangleAttributes, uv) == 96);

// Texture indices are into Scene::textures (the caller binds them in Set 1's array in that
// order), -1 = none. Colour = base_color × texture (sRGB decoded); metallic × texture.b;
// roughness × texture.g; emission × texture.rgb (sRGB decoded); transmission × texture.r. Texture
// slot k (TextureSlot order) is sampled at uv' = (uv_transform[k][0].xy, .zw) columns × uv +
// uv_transform[k][1].xy (KHR_texture_transform as a 2×3 matrix).
struct alignas(16) GpuMaterial {
    glm::vec3 base_color{1.0f};
    float metallic = 0.0f;
    glm::vec3 emission{0.0f};  // emitted radiance
    float roughness = 1.0f;    // perceptual; GGX alpha = roughness^2
    int32_t base_color_texture = -1;
    int32_t metallic_roughness_texture = -1;
    int32_t normal_texture = -1;
    int32_t emissive_texture = -1;
    float normal_scale = 1.0f;
    float specular = 1.0f;  // dielectric F0 = 0.04 × specular (0: pure Lambertian)
    int32_t transmission_texture = -1;
    uint32_t flags = 0;          // kGpuMaterialThinWalled | kGpuMaterialShadowTransparent
    glm::vec3 absorption{0.0f};  // Beer's law coefficient per scene unit (volume only)
    float transmission = 0.0f;
    float ior = 1.5f;
    uint32_t reserved[3]{};
    glm::vec4 uv_transform[kTextureSlotCount][2]{};
};
inline constexpr uint32_t kGpuMaterialThinWalled = 1u;
// Shadow rays pass through it (scene_trace_transmittance): a smooth thin-walled dielectric whose
// transmittance is a constant of the material and the angle — transmission > 0, GGX alpha below
// the shader's delta threshold, no base-colour, metallic-roughness, normal, transmission or
// emissive texture and no emission. Light through such a shell keeps its direction, so next-event
// estimation can see lamps behind glass panes and thin glass shells exactly.
inline constexpr uint32_t kGpuMaterialShadowTransparent = 2u;
// GpuSceneHeader::flags: some material is shadow-transparent (else shadow rays take the any-hit walk).
inline constexpr uint32_t kGpuSceneHasShadowTransparent = 1u;
// GGX alpha (roughness²) below which a dielectric is a delta surface (pathtrace.comp).
inline constexpr float kGpuDeltaAlpha = 1e-3f;
static_assert(sizeof(GpuMaterial) == 256);
static_assert(offsetof(GpuMaterial, specular) == 52);
static_assert(offsetof(GpuMaterial, absorption) == 64);
static_assert(offsetof(GpuMaterial, ior) == 80);
static_assert(offsetof(GpuMaterial, uv_transform) == 96);
static_assert(offsetof(GpuMaterial, emission) == 16);
static_assert(offsetof(GpuMaterial, roughness) == 28);
static_assert(offsetof(GpuMaterial, base_color_texture) == 32);
static_assert(offsetof(GpuMaterial, normal_scale) == 48);

// An emitter for next-event estimation, chosen with probability `pdf` by searching the inclusive
// `cdf` (the last entry's cdf is exactly 1); then a point uniform in area, so the area density of a
// sampled point is pdf / area. `pdf` mixes two choices (kEmitterLightShare): by power over all
// emissive triangles, and one light (emissive mesh) uniformly, then by power within it — so a light
// whose power mostly misses the scene (a sun disc 500 m away, whose power grows with the square of
// its distance) cannot starve the lamps next to the objects of samples.
// The share of next-event samples that pick a light uniformly (the rest pick by power): at most a
// 2x variance cost where power sampling was right, unbounded gains where it was not.
inline constexpr double kEmitterLightShare = 0.5;

struct alignas(16) GpuEmissiveTriangle {
    uint32_t triangle = 0;  // index into the triangle buffers
    float area = 0.0f;
    float pdf = 0.0f;
    float cdf = 0.0f;
};
static_assert(sizeof(GpuEmissiveTriangle) == 16);

struct alignas(16) GpuSphere {
    glm::vec3 center{0.0f};
    float radius = 1.0f;
    uint32_t material = 0;
    uint32_t reserved[3]{};
};
static_assert(sizeof(GpuSphere) == 32);
static_assert(offsetof(GpuSphere, material) == 16);

// Importance sampling of a lat-long map (pdf ∝ the largest luminance of a texel's 3×3
// neighbourhood × sin theta — the neighbourhood covers every texel a bilinear lookup in it reads,
// so no direction with light has zero density), as alias tables (Vose) built in double: a row,
// then a texel in it, each in O(1), and every probability stored as itself (no CDF differences,
// which lose the dim texels of a high-dynamic-range 16k row in float).
//   pick among n entries with u: i = floor(u n), f = u n - i; entry i if f < threshold[i], else
//   alias[i]; the fraction left (f / threshold or (f - threshold) / (1 - threshold)) places the
//   sample inside the texel. Solid-angle pdf = p(y) p(x | y) W H / (2 pi^2 sin theta).
struct EnvironmentAliasEntry {
    float threshold = 1.0f;
    uint32_t alias = 0;
    float probability = 0.0f;  // of this entry (discrete), exact to float rounding
};
static_assert(sizeof(EnvironmentAliasEntry) == 12);

struct EnvironmentDistribution {
    uint32_t width = 0;
    uint32_t height = 0;
    std::vector<EnvironmentAliasEntry> conditional;  // width × height, row by row
    std::vector<EnvironmentAliasEntry> marginal;     // height
    bool sampleable = false;                         // false: the map is black

    // Map-space direction and solid-angle pdf for uniform numbers `u` in [0, 1)^2 (CPU mirror of
    // the shader, for tests).
    [[nodiscard]] glm::vec3 sample(glm::vec2 u, float* pdf) const;
    // Solid-angle pdf of map-space direction `d` (unit).
    [[nodiscard]] float pdf(glm::vec3 d) const;
};
// Contents of the scene buffers. Every array holds at least one element (a zeroed dummy when
// its count is 0) so it can back a Vulkan buffer; the header holds the real counts.
struct GpuScene {
    GpuSceneHeader header;
    std::vector<GpuBvhNode> nodes;
    std::vector<GpuTriangle> triangles;
    std::vector<GpuTriangleAttributes> attributes;
    std::vector<GpuMaterial> materials;
    std::vector<GpuEmissiveTriangle> emissive;
    std::vector<GpuSphere> spheres;
    // triangle_source[i]: index into Scene::traced_triangles() of GPU triangle i.
    std::vector<uint32_t> triangle_source;
    // The environment map (bindings 7-9): texels and its sampling distribution; one zero each
    // without a map.
    std::vector<float> env_texels;
    std::vector<EnvironmentAliasEntry> env_conditional;
    std::vector<EnvironmentAliasEntry> env_marginal;
};

[[nodiscard]] EnvironmentDistribution build_environment_distribution(const EnvironmentMap& map);

// Map-space direction of lat-long coordinates (u, v) and back (see EnvironmentMap).
[[nodiscard]] glm::vec3 environment_direction(glm::vec2 uv);
[[nodiscard]] glm::vec2 environment_uv(glm::vec3 d);

// Validates `scene`, builds its BVH (bvh.h) over the traced triangles and flattens everything.
// Deterministic. Fails with the validation error, or kInvalidArgument if the scene has more
// materials or triangles than 32-bit indices allow.
[[nodiscard]] Result<GpuScene> flatten_scene(const Scene& scene, const BvhBuildOptions& options = {});

}  // namespace himalaya::scene
