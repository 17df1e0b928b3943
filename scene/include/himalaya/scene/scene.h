#pragma once
// A renderable scene on the CPU: world-space triangle meshes grouped by material, analytic
// spheres, metallic-roughness materials, RGBA8 textures, a camera, a uniform environment and a
// directional light. Both render paths consume it: the raster path draws `meshes`, the path
// tracer flattens it with flatten_scene() (gpu_scene.h).
//
// Conventions: right-handed world, +y up in the built-in scenes; lengths in the scene's own unit
// (the Cornell box keeps the measured millimetres, glTF files are in metres); radiance and
// emission are linear RGB. Triangles are counter-clockwise seen from the side their geometric
// normal cross(v1 - v0, v2 - v0) points to; surfaces are two-sided for reflection, emitters emit
// on the geometric-normal side only.
//
// Thread safety: a plain value; concurrent reads are safe, writes need outside synchronization.
#include <himalaya/base/color.h>
#include <himalaya/base/result.h>
#include <himalaya/scene/bvh.h>

#include <glm/glm.hpp>

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace himalaya::scene {

struct Vertex {
    glm::vec3 position{0.0f};
    glm::vec3 normal{0.0f, 1.0f, 0.0f};  // unit shading normal
    glm::vec2 uv{0.0f};                  // glTF convention: (0, 0) is the top-left of the image
    glm::vec4 tangent{0.0f};             // xyz unit tangent, w bitangent sign; 0 when absent
};

// Triangles of one material, in world space.
struct Mesh {
    std::string name;
    std::vector<Vertex> vertices;
    std::vector<uint32_t> indices;  // 3 per triangle
    uint32_t material = 0;          // index into Scene::materials
    bool has_tangents = false;      // vertex tangents are meaningful
    // >= 0: this mesh only tessellates Scene::spheres[analytic_sphere] for the raster path; the
    // path tracer skips it and intersects the exact sphere instead.
    int32_t analytic_sphere = -1;

    [[nodiscard]] uint32_t triangle_count() const { return uint32_t(indices.size() / 3); }
};

// The texture slots of a Material (index into Material::texture_transforms).
enum class TextureSlot : uint32_t { kBaseColor, kMetallicRoughness, kNormal, kEmissive, kTransmission, kCount };
inline constexpr size_t kTextureSlotCount = size_t(TextureSlot::kCount);

// KHR_texture_transform: uv' = offset + R(rotation) × (scale ∘ uv), with R rotating by `rotation`
// radians counter-clockwise in uv space (glTF's matrix: translation × rotation × scale).
struct TextureTransform {
    glm::vec2 offset{0.0f};
    glm::vec2 scale{1.0f};
    float rotation = 0.0f;

    [[nodiscard]] bool is_identity() const {
        return offset == glm::vec2(0.0f) && scale == glm::vec2(1.0f) && rotation == 0.0f;
    }
    [[nodiscard]] glm::vec2 apply(glm::vec2 uv) const;
};

// glTF metallic-roughness material. Factors multiply the texture values (glTF 2.0 semantics).
//
// Layers, as glTF stacks them: a metal (weight `metallic`) over a dielectric base whose GGX
// specular layer (F0 = 0.04 × specular, or from `ior`) sits over either a Lambertian diffuse
// layer or, for the fraction `transmission`, a GGX dielectric BTDF with the same roughness
// (KHR_materials_transmission). Refraction follows `ior`; Fresnel is the exact dielectric one, so
// total internal reflection occurs. `thin_walled` (glTF without KHR_materials_volume, or with
// thicknessFactor 0) refracts into and out of an infinitely thin shell: the ray keeps its
// direction (smooth) or is mirrored through the surface (rough). Otherwise the mesh is a closed
// volume and light inside it is absorbed by Beer's law: per unit length the transmittance is
// attenuation_color^(1 / attenuation_distance) (KHR_materials_volume; distance 0 = no absorption).
struct Material {
    std::string name;
    glm::vec3 base_color{1.0f};  // linear reflectance (albedo) for dielectrics, F0 for metals
    float metallic = 0.0f;
    float roughness = 1.0f;    // perceptual roughness; GGX alpha = roughness^2
    glm::vec3 emission{0.0f};  // emitted radiance, linear RGB (glTF emissive factor × strength)
    float normal_scale = 1.0f;
    // Dielectric specular strength (KHR_materials_specular's specularFactor): F0 = 0.04 × specular
    // for dielectrics. 0 gives a pure Lambertian surface (built-in scenes), 1 is glTF's default.
    float specular = 1.0f;
    // Indices into Scene::textures, -1 = none. Metallic-roughness reads B = metallic, G = roughness.
    int32_t base_color_texture = -1;
    int32_t metallic_roughness_texture = -1;
    int32_t normal_texture = -1;
    int32_t emissive_texture = -1;
    int32_t transmission_texture = -1;                                     // R multiplies `transmission`
    std::array<TextureTransform, kTextureSlotCount> texture_transforms{};  // by TextureSlot

    float transmission = 0.0f;  // 0..1, fraction of the dielectric base that refracts
    float ior = 1.5f;           // index of refraction (KHR_materials_ior), >= 1
    bool thin_walled = true;
    glm::vec3 attenuation_color{1.0f};
    float attenuation_distance = 0.0f;  // scene units; 0 = infinite (no absorption)

    [[nodiscard]] bool is_emissive() const { return emission.r > 0.0f || emission.g > 0.0f || emission.b > 0.0f; }
};

enum class TextureWrap { kRepeat, kClampToEdge, kMirroredRepeat };

// A decoded image, RGBA8, row 0 at the top. `srgb`: texels are sRGB-encoded colour (base colour,
// emissive) and must be decoded to linear when sampled; false for data (normals,
// metallic-roughness). An image used both ways appears twice, once per flag.
struct Texture {
    std::string name;
    uint32_t width = 0;
    uint32_t height = 0;
    std::vector<uint8_t> rgba8;  // width * height * 4 bytes
    bool srgb = true;
    TextureWrap wrap_u = TextureWrap::kRepeat;
    TextureWrap wrap_v = TextureWrap::kRepeat;
    bool nearest = false;  // nearest-neighbour magnification and minification, else linear
};

// An exact sphere for the path tracer (see Mesh::analytic_sphere for its raster stand-in).
struct Sphere {
    glm::vec3 center{0.0f};
    float radius = 1.0f;
    uint32_t material = 0;
};

// Pinhole camera. Image +x is right() = normalize(cross(forward(), up)); image +y (towards the
// top row) is cross(right(), forward()). The aspect ratio (width / height) comes at render time.
struct Camera {
    glm::vec3 position{0.0f, 0.0f, 5.0f};
    glm::vec3 target{0.0f};
    glm::vec3 up{0.0f, 1.0f, 0.0f};
    float vertical_fov_degrees = 45.0f;
    float near_plane = 0.01f;  // raster depth range, scene units
    float far_plane = 1000.0f;

    [[nodiscard]] glm::vec3 forward() const;
    [[nodiscard]] glm::vec3 right() const;
    [[nodiscard]] glm::vec3 image_up() const;
    // Right-handed look-at view matrix (camera looks down its -z).
    [[nodiscard]] glm::mat4 view_matrix() const;
    // Vulkan projection: depth 0 at near_plane to 1 at far_plane, clip y flipped so that image
    // row 0 is the top of the picture.
    [[nodiscard]] glm::mat4 projection_matrix(float aspect) const;
    // Unit direction of the primary ray through `screen` in [-1, 1]^2, where (-1, -1) is the
    // bottom-left corner of the image and (1, 1) the top-right. For pixel (px, py) of a W×H image
    // with row 0 at the top: screen = (2 (px + 0.5) / W - 1, 1 - 2 (py + 0.5) / H).
    [[nodiscard]] glm::vec3 ray_direction(glm::vec2 screen, float aspect) const;
};

// A latitude-longitude (equirectangular) HDR environment image: linear RGB, row 0 at the top.
// Direction of texel centre (x, y) with u = (x + 0.5) / width, v = (y + 0.5) / height:
// phi = 2 pi u, theta = pi v, d = (sin theta cos phi, cos theta, sin theta sin phi) — +y is up,
// the image's centre column (u = 0.5) looks down -x, its left and right edges look down +x.
struct EnvironmentMap {
    std::string name;
    uint32_t width = 0;
    uint32_t height = 0;
    std::vector<float> rgb;  // width × height × 3, finite and >= 0
};

// Light arriving from infinitely far away in every direction (path tracer and raster ambient).
// Without a map it is the uniform `radiance`; with one it is intensity × map(R_y(-rotation) d):
// the map turned by `rotation_degrees` about +y (counter-clockwise seen from above).
struct Environment {
    glm::vec3 radiance{0.0f};  // uniform radiance, linear RGB (used when `map` is null)
    std::shared_ptr<const EnvironmentMap> map;
    float rotation_degrees = 0.0f;
    float intensity = 1.0f;

    // The mean radiance over the sphere of directions (the raster path's ambient term).
    [[nodiscard]] glm::vec3 mean_radiance() const;
};

// Reads a lat-long environment map: .exr (the main RGB layer) or Radiance .hdr. Fails with one
// line naming the file when it cannot be read, is not 2:1 within one texel (any size up to
// 65536 × 32768), or holds NaN or infinite texels (the first one's position is named). Negative
// values (lossy EXR compression leaves some around bright texels) are clamped to 0 with a warning.
// With `negative_clamped` set, the number of clamped values is stored there instead of warned about.
[[nodiscard]] Result<std::shared_ptr<const EnvironmentMap>> load_environment_map(const std::string& path,
                                                                                 size_t* negative_clamped = nullptr);

// The raster path's light. The path tracer ignores it (it lights with emitters + environment).
struct DirectionalLight {
    glm::vec3 direction{0.0f, 1.0f, 0.0f};  // unit vector from the surface towards the light
    glm::vec3 color{1.0f};
    float intensity = 1.0f;  // irradiance scale: E = color × intensity
};

// Identifies one path-traced triangle: triangle `triangle` (indices 3t..3t+2) of meshes[mesh].
struct TriangleRef {
    uint32_t mesh = 0;
    uint32_t triangle = 0;
};

// A triangle with an emissive material, for next-event estimation.
struct EmissiveTriangle {
    uint32_t triangle = 0;     // index into Scene::traced_triangles()
    float area = 0.0f;         // scene units squared
    glm::vec3 radiance{0.0f};  // mean emitted radiance (emission × mean of the emissive texture)
    float power = 0.0f;        // pi × luminance(radiance) × area: one-sided Lambertian emitter
    uint32_t mesh = 0;         // index into Scene::meshes (its light: the selection mixes per light)
};

struct Scene {
    std::string name;
    std::vector<Mesh> meshes;
    std::vector<Material> materials;
    std::vector<Texture> textures;
    std::vector<Sphere> spheres;
    Camera camera;
    Environment environment;
    DirectionalLight light;

    // Derived by update_derived(): bounds of all geometry, spheres included, and the emitters
    // (emissive triangles among the traced ones, in traced_triangles() order).
    Aabb bounds;
    std::vector<EmissiveTriangle> emissive_triangles;

    // Recomputes `bounds` and `emissive_triangles`; call after editing geometry or materials.
    void update_derived();
    // Checks every index (vertex, material, texture, sphere, emitter), triangle counts,
    // finiteness, sphere radii, texture sizes and the camera; the message names the offender.
    [[nodiscard]] Status validate() const;
    // The triangles the path tracer sees: every mesh with analytic_sphere < 0, in mesh order,
    // triangles in index order. Its index is the "traced triangle index" used by emitters.
    [[nodiscard]] std::vector<TriangleRef> traced_triangles() const;
    [[nodiscard]] Triangle triangle(TriangleRef ref) const;
    [[nodiscard]] size_t triangle_count() const;  // all meshes, raster stand-ins included
};

// Loads a scene by name or path: "cornell" and "furnace" are built in (builtin_scenes.h);
// "random:SEED" is make_random_scene(SEED) (random_scene.h; a bad SEED is kInvalidArgument); a path
// ending in .gltf or .glb is read by load_gltf(). Anything else fails with kNotFound and a message
// that lists the built-in scenes.
[[nodiscard]] Result<Scene> load_scene(std::string_view name_or_path);

// Relative luminance of linear Rec.709 RGB (base::luminance).
[[nodiscard]] inline float luminance(const glm::vec3& rgb) {
    return base::luminance(rgb.r, rgb.g, rgb.b);
}

}  // namespace himalaya::scene
