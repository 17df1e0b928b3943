#include <himalaya/scene/builtin_scenes.h>
#include <himalaya/scene/gltf_loader.h>
#include <himalaya/scene/random_scene.h>
#include <himalaya/scene/scene.h>

#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <string>

namespace himalaya::scene {

namespace {

bool finite(const glm::vec3& v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

float srgb_to_linear(uint8_t value) {
    return base::linear_from_srgb(float(value) / 255.0f);
}

// Mean linear RGB of a texture (decoded from sRGB when flagged); (1, 1, 1) for an empty one.
glm::vec3 mean_color(const Texture& texture) {
    const size_t texels = size_t(texture.width) * texture.height;
    if (texels == 0 || texture.rgba8.size() < texels * 4) return glm::vec3(1.0f);
    glm::dvec3 sum(0.0);
    for (size_t i = 0; i < texels; ++i) {
        const uint8_t* p = &texture.rgba8[i * 4];
        if (texture.srgb) {
            sum += glm::dvec3(srgb_to_linear(p[0]), srgb_to_linear(p[1]), srgb_to_linear(p[2]));
        } else {
            sum += glm::dvec3(p[0], p[1], p[2]) / 255.0;
        }
    }
    return glm::vec3(sum / double(texels));
}

std::string lower(std::string_view s) {
    std::string out(s);
    std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return out;
}

}  // namespace

glm::vec3 Camera::forward() const {
    return glm::normalize(target - position);
}

glm::vec3 Camera::right() const {
    return glm::normalize(glm::cross(forward(), up));
}

glm::vec3 Camera::image_up() const {
    return glm::cross(right(), forward());
}

glm::mat4 Camera::view_matrix() const {
    return glm::lookAtRH(position, target, up);
}

glm::mat4 Camera::projection_matrix(float aspect) const {
    glm::mat4 p = glm::perspectiveRH_ZO(glm::radians(vertical_fov_degrees), aspect, near_plane, far_plane);
    p[1][1] = -p[1][1];
    return p;
}

glm::vec3 Camera::ray_direction(glm::vec2 screen, float aspect) const {
    const float tan_half = std::tan(glm::radians(vertical_fov_degrees) * 0.5f);
    return glm::normalize(forward() + screen.x * tan_half * aspect * right() + screen.y * tan_half * image_up());
}

void Scene::update_derived() {
    bounds = Aabb{};
    for (const Mesh& mesh : meshes) {
        for (const Vertex& v : mesh.vertices) bounds.extend(v.position);
    }
    for (const Sphere& s : spheres) {
        bounds.extend(s.center - glm::vec3(s.radius));
        bounds.extend(s.center + glm::vec3(s.radius));
    }

    std::vector<glm::vec3> material_radiance(materials.size(), glm::vec3(0.0f));
    for (size_t m = 0; m < materials.size(); ++m) {
        const Material& material = materials[m];
        if (!material.is_emissive()) continue;
        glm::vec3 scale(1.0f);
        const int32_t t = material.emissive_texture;
        if (t >= 0 && size_t(t) < textures.size()) scale = mean_color(textures[size_t(t)]);
        material_radiance[m] = material.emission * scale;
    }

    emissive_triangles.clear();
    uint32_t traced = 0;
    for (const Mesh& mesh : meshes) {
        if (mesh.analytic_sphere >= 0) continue;
        const bool emissive = mesh.material < materials.size() && luminance(material_radiance[mesh.material]) > 0.0f;
        for (uint32_t t = 0; t < mesh.triangle_count(); ++t, ++traced) {
            if (!emissive) continue;
            const Triangle tri = triangle(TriangleRef{uint32_t(&mesh - meshes.data()), t});
            const float area = 0.5f * glm::length(glm::cross(tri.v1 - tri.v0, tri.v2 - tri.v0));
            if (!(area > 0.0f) || !std::isfinite(area)) continue;
            const glm::vec3 radiance = material_radiance[mesh.material];
            const float power = std::numbers::pi_v<float> * luminance(radiance) * area;
            emissive_triangles.push_back(
                EmissiveTriangle{traced, area, radiance, power, uint32_t(&mesh - meshes.data())});
        }
    }
}

Status Scene::validate() const {
    auto fail = [&](const std::string& what) {
        return make_error(ErrorCode::kFormatError, "scene '" + name + "': " + what);
    };
    for (size_t m = 0; m < meshes.size(); ++m) {
        const Mesh& mesh = meshes[m];
        const std::string where = "mesh " + std::to_string(m) + " ('" + mesh.name + "')";
        if (mesh.indices.size() % 3 != 0) {
            return fail(where + " has " + std::to_string(mesh.indices.size()) + " indices, not a multiple of 3");
        }
        if (mesh.material >= materials.size()) {
            return fail(where + " uses material " + std::to_string(mesh.material) + " but the scene has " +
                        std::to_string(materials.size()));
        }
        if (mesh.analytic_sphere >= 0 && size_t(mesh.analytic_sphere) >= spheres.size()) {
            return fail(where + " stands in for sphere " + std::to_string(mesh.analytic_sphere) +
                        " but the scene has " + std::to_string(spheres.size()));
        }
        for (uint32_t index : mesh.indices) {
            if (index >= mesh.vertices.size()) {
                return fail(where + " has vertex index " + std::to_string(index) + " out of range (" +
                            std::to_string(mesh.vertices.size()) + " vertices)");
            }
        }
        for (size_t v = 0; v < mesh.vertices.size(); ++v) {
            const Vertex& vertex = mesh.vertices[v];
            if (!finite(vertex.position) || !finite(vertex.normal) || !std::isfinite(vertex.uv.x) ||
                !std::isfinite(vertex.uv.y)) {
                return fail(where + " vertex " + std::to_string(v) + " is not finite");
            }
        }
    }
    for (size_t m = 0; m < materials.size(); ++m) {
        const Material& material = materials[m];
        const std::string where = "material " + std::to_string(m) + " ('" + material.name + "')";
        for (int32_t t : {material.base_color_texture, material.metallic_roughness_texture, material.normal_texture,
                          material.emissive_texture, material.transmission_texture}) {
            if (t < -1 || t >= int32_t(textures.size())) {
                return fail(where + " uses texture " + std::to_string(t) + " but the scene has " +
                            std::to_string(textures.size()));
            }
        }
        if (!finite(material.base_color) || !finite(material.emission) || !std::isfinite(material.metallic) ||
            !std::isfinite(material.roughness) || !std::isfinite(material.normal_scale) ||
            !std::isfinite(material.transmission) || !finite(material.attenuation_color) ||
            !std::isfinite(material.attenuation_distance)) {
            return fail(where + " has a non-finite factor");
        }
        if (!(material.ior >= 1.0f) || !std::isfinite(material.ior)) {
            return fail(where + " has index of refraction " + std::to_string(material.ior) + " (must be >= 1)");
        }
        if (material.attenuation_distance < 0.0f) {
            return fail(where + " has a negative attenuation distance");
        }
        for (const TextureTransform& transform : material.texture_transforms) {
            if (!std::isfinite(transform.offset.x) || !std::isfinite(transform.offset.y) ||
                !std::isfinite(transform.scale.x) || !std::isfinite(transform.scale.y) ||
                !std::isfinite(transform.rotation)) {
                return fail(where + " has a non-finite texture transform");
            }
        }
    }
    for (size_t t = 0; t < textures.size(); ++t) {
        const Texture& texture = textures[t];
        if (texture.width == 0 || texture.height == 0 ||
            texture.rgba8.size() != size_t(texture.width) * texture.height * 4) {
            return fail("texture " + std::to_string(t) + " ('" + texture.name + "') is " +
                        std::to_string(texture.width) + "x" + std::to_string(texture.height) + " but holds " +
                        std::to_string(texture.rgba8.size()) + " bytes");
        }
    }
    for (size_t s = 0; s < spheres.size(); ++s) {
        const Sphere& sphere = spheres[s];
        if (!finite(sphere.center) || !(sphere.radius > 0.0f) || !std::isfinite(sphere.radius)) {
            return fail("sphere " + std::to_string(s) + " needs a finite center and a radius > 0");
        }
        if (sphere.material >= materials.size()) {
            return fail("sphere " + std::to_string(s) + " uses material " + std::to_string(sphere.material) +
                        " but the scene has " + std::to_string(materials.size()));
        }
    }
    size_t traced = 0;
    for (const Mesh& mesh : meshes) traced += mesh.analytic_sphere < 0 ? mesh.triangle_count() : 0;
    for (const EmissiveTriangle& e : emissive_triangles) {
        if (e.triangle >= traced) {
            return fail("emissive triangle " + std::to_string(e.triangle) + " is out of range (" +
                        std::to_string(traced) + " traced triangles): call update_derived() after editing");
        }
    }
    if (!finite(environment.radiance) || !std::isfinite(environment.intensity) || environment.intensity < 0.0f ||
        !std::isfinite(environment.rotation_degrees)) {
        return fail("the environment needs finite radiance, rotation and an intensity >= 0");
    }
    if (environment.map &&
        (environment.map->width == 0 || environment.map->height == 0 ||
         environment.map->rgb.size() != size_t(environment.map->width) * environment.map->height * 3)) {
        return fail("the environment map '" + environment.map->name + "' has an inconsistent size");
    }
    const glm::vec3 view = camera.target - camera.position;
    if (!finite(camera.position) || !finite(camera.target) || !finite(camera.up) || !(glm::length(view) > 0.0f) ||
        !(glm::length(glm::cross(glm::normalize(view), camera.up)) > 1e-6f)) {
        return fail(
            "the camera needs distinct finite position and target and an up vector not "
            "parallel to the view direction");
    }
    if (!(camera.vertical_fov_degrees > 0.0f && camera.vertical_fov_degrees < 180.0f)) {
        return fail("the camera's vertical field of view must be in (0, 180) degrees, got " +
                    std::to_string(camera.vertical_fov_degrees));
    }
    if (!(camera.near_plane > 0.0f && camera.far_plane > camera.near_plane) || !std::isfinite(camera.far_plane)) {
        return fail("the camera needs 0 < near_plane < far_plane (finite)");
    }
    if (!finite(environment.radiance) || !finite(light.direction) || !finite(light.color) ||
        !std::isfinite(light.intensity)) {
        return fail("the environment or the light is not finite");
    }
    return {};
}

std::vector<TriangleRef> Scene::traced_triangles() const {
    std::vector<TriangleRef> refs;
    for (uint32_t m = 0; m < meshes.size(); ++m) {
        if (meshes[m].analytic_sphere >= 0) continue;
        for (uint32_t t = 0; t < meshes[m].triangle_count(); ++t) refs.push_back(TriangleRef{m, t});
    }
    return refs;
}

Triangle Scene::triangle(TriangleRef ref) const {
    const Mesh& mesh = meshes[ref.mesh];
    const uint32_t* i = &mesh.indices[size_t(ref.triangle) * 3];
    return Triangle{mesh.vertices[i[0]].position, mesh.vertices[i[1]].position, mesh.vertices[i[2]].position};
}

size_t Scene::triangle_count() const {
    size_t count = 0;
    for (const Mesh& mesh : meshes) count += mesh.triangle_count();
    return count;
}

Result<Scene> load_scene(std::string_view name_or_path) {
    auto random_seed = parse_random_scene_name(name_or_path);
    if (!random_seed) return random_seed.error();
    if (*random_seed) return make_random_scene(**random_seed);
    for (std::string_view builtin : builtin_scene_names()) {
        if (name_or_path == builtin) return make_builtin_scene(builtin);
    }
    const std::filesystem::path path{std::string(name_or_path)};
    const std::string extension = lower(path.extension().string());
    if (extension == ".gltf" || extension == ".glb") return load_gltf(path);

    std::string builtins;
    for (std::string_view builtin : builtin_scene_names()) {
        builtins += (builtins.empty() ? "" : ", ") + std::string(builtin);
    }
    std::error_code ec;
    if (!name_or_path.empty() && std::filesystem::exists(path, ec)) {
        return make_error(ErrorCode::kFormatError,
                          path.string() + ": unsupported scene file type '" + path.extension().string() +
                              "' (expected .gltf or .glb, or a built-in scene: " + builtins + ")");
    }
    return make_error(ErrorCode::kNotFound, "unknown scene '" + std::string(name_or_path) +
                                                "': expected a built-in scene (" + builtins +
                                                "), random:SEED or a .gltf/.glb file");
}

}  // namespace himalaya::scene
