#include <himalaya/scene/builtin_scenes.h>
#include "mesh_building.h"

#include <array>
#include <cmath>
#include <numbers>
#include <string>

namespace himalaya::scene {

namespace detail {

void push_facing(Mesh& mesh, uint32_t i0, uint32_t i1, uint32_t i2, const glm::vec3& facing) {
    const glm::vec3& p0 = mesh.vertices[i0].position;
    const glm::vec3 n = glm::cross(mesh.vertices[i1].position - p0, mesh.vertices[i2].position - p0);
    if (glm::dot(n, facing) < 0.0f) std::swap(i1, i2);
    mesh.indices.insert(mesh.indices.end(), {i0, i1, i2});
}

void add_quad(Mesh& mesh, const std::array<glm::vec3, 4>& corners, const glm::vec3& toward, glm::vec2 uv_scale) {
    const glm::vec3 center = 0.25f * (corners[0] + corners[1] + corners[2] + corners[3]);
    glm::vec3 normal = glm::normalize(glm::cross(corners[2] - corners[0], corners[3] - corners[1]));
    if (glm::dot(normal, toward - center) < 0.0f) normal = -normal;
    const auto base = uint32_t(mesh.vertices.size());
    constexpr std::array<glm::vec2, 4> kUvs = {glm::vec2(0, 0), glm::vec2(1, 0), glm::vec2(1, 1), glm::vec2(0, 1)};
    for (int i = 0; i < 4; ++i) {
        mesh.vertices.push_back(Vertex{corners[i], normal, kUvs[i] * uv_scale, glm::vec4(0.0f)});
    }
    push_facing(mesh, base, base + 1, base + 2, normal);
    push_facing(mesh, base, base + 2, base + 3, normal);
}

}  // namespace detail

namespace {

using detail::add_quad;
using detail::push_facing;

constexpr std::array<std::string_view, 2> kBuiltinNames = {"cornell", "furnace"};

// The five visible faces of a block given as its top quad and its height above the floor; faces
// point away from the block's center.
void add_block(Mesh& mesh, const std::array<glm::vec3, 4>& top) {
    glm::vec3 center(0.0f);
    for (const glm::vec3& p : top) center += 0.25f * glm::vec3(p.x, 0.5f * p.y, p.z);
    add_quad(mesh, top, top[0] + glm::vec3(0.0f, 1000.0f, 0.0f));
    for (int i = 0; i < 4; ++i) {
        const glm::vec3 a = top[i];
        const glm::vec3 b = top[(i + 1) % 4];
        const std::array<glm::vec3, 4> side = {glm::vec3(a.x, 0.0f, a.z), a, b, glm::vec3(b.x, 0.0f, b.z)};
        const glm::vec3 mid = 0.25f * (side[0] + side[1] + side[2] + side[3]);
        add_quad(mesh, side, mid + (mid - center));
    }
}

Material lambertian(std::string name, glm::vec3 albedo) {
    Material m;
    m.name = std::move(name);
    m.base_color = albedo;
    m.metallic = 0.0f;
    m.roughness = 1.0f;
    m.specular = 0.0f;  // pure Lambertian, as the reference scenes define them
    return m;
}

}  // namespace

Scene make_cornell_box_scene() {
    Scene scene;
    scene.name = "cornell";
    scene.materials = {
        lambertian("white", {0.725f, 0.71f, 0.68f}),
        lambertian("red", {0.63f, 0.065f, 0.05f}),
        lambertian("green", {0.14f, 0.45f, 0.091f}),
        lambertian("light", {0.78f, 0.78f, 0.78f}),
    };
    scene.materials[3].emission = {17.0f, 12.0f, 4.0f};

    const glm::vec3 room_center(278.0f, 274.4f, 279.6f);
    auto make_mesh = [](std::string name, uint32_t material) {
        Mesh mesh;
        mesh.name = std::move(name);
        mesh.material = material;
        return mesh;
    };
    Mesh white = make_mesh("white", 0);
    Mesh red = make_mesh("red wall", 1);
    Mesh green = make_mesh("green wall", 2);
    Mesh light = make_mesh("light", 3);

    // Measured geometry (mm) of the Cornell University data set.
    add_quad(white, {{{552.8f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 559.2f}, {549.6f, 0.0f, 559.2f}}},
             room_center);  // floor
    add_quad(white, {{{556.0f, 548.8f, 0.0f}, {556.0f, 548.8f, 559.2f}, {0.0f, 548.8f, 559.2f}, {0.0f, 548.8f, 0.0f}}},
             room_center);  // ceiling
    add_quad(white, {{{549.6f, 0.0f, 559.2f}, {0.0f, 0.0f, 559.2f}, {0.0f, 548.8f, 559.2f}, {556.0f, 548.8f, 559.2f}}},
             room_center);  // back wall
    add_quad(red, {{{552.8f, 0.0f, 0.0f}, {549.6f, 0.0f, 559.2f}, {556.0f, 548.8f, 559.2f}, {556.0f, 548.8f, 0.0f}}},
             room_center);  // left wall, as the camera sees it
    add_quad(green, {{{0.0f, 0.0f, 559.2f}, {0.0f, 0.0f, 0.0f}, {0.0f, 548.8f, 0.0f}, {0.0f, 548.8f, 559.2f}}},
             room_center);  // right wall
    add_block(white, {{{130.0f, 165.0f, 65.0f},
                       {82.0f, 165.0f, 225.0f},
                       {240.0f, 165.0f, 272.0f},
                       {290.0f, 165.0f, 114.0f}}});  // short block
    add_block(white, {{{423.0f, 330.0f, 247.0f},
                       {265.0f, 330.0f, 296.0f},
                       {314.0f, 330.0f, 456.0f},
                       {472.0f, 330.0f, 406.0f}}});  // tall block
    // The light sits 0.1 mm below the ceiling so the two never coincide.
    add_quad(light,
             {{{343.0f, 548.7f, 227.0f}, {343.0f, 548.7f, 332.0f}, {213.0f, 548.7f, 332.0f}, {213.0f, 548.7f, 227.0f}}},
             {278.0f, 0.0f, 279.5f});
    scene.meshes = {std::move(white), std::move(red), std::move(green), std::move(light)};

    scene.camera.position = {278.0f, 273.0f, -800.0f};
    scene.camera.target = {278.0f, 273.0f, 0.0f};
    scene.camera.up = {0.0f, 1.0f, 0.0f};
    scene.camera.vertical_fov_degrees = float(2.0 * std::atan(12.5 / 35.0) * 180.0 / std::numbers::pi);
    scene.camera.near_plane = 10.0f;
    scene.camera.far_plane = 5000.0f;
    scene.environment.radiance = glm::vec3(0.0f);
    scene.light.direction = glm::normalize(glm::vec3(0.15f, 1.0f, -0.35f));
    scene.light.color = glm::vec3(17.0f, 12.0f, 4.0f) / 17.0f;
    scene.light.intensity = 1.0f;
    scene.update_derived();
    return scene;
}

Mesh tessellate_sphere(const Sphere& sphere, int32_t sphere_index, uint32_t rings) {
    rings = std::max(rings, 2u);
    const uint32_t segments = 2 * rings;
    Mesh mesh;
    mesh.name = "sphere " + std::to_string(sphere_index);
    mesh.material = sphere.material;
    mesh.analytic_sphere = sphere_index;
    const float pi = std::numbers::pi_v<float>;
    for (uint32_t i = 0; i <= rings; ++i) {
        const float theta = pi * float(i) / float(rings);
        for (uint32_t j = 0; j <= segments; ++j) {
            const float phi = 2.0f * pi * float(j) / float(segments);
            const glm::vec3 n(std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi));
            mesh.vertices.push_back(Vertex{sphere.center + sphere.radius * n, n,
                                           glm::vec2(float(j) / float(segments), float(i) / float(rings)),
                                           glm::vec4(0.0f)});
        }
    }
    auto at = [&](uint32_t i, uint32_t j) { return i * (segments + 1) + j; };
    for (uint32_t i = 0; i < rings; ++i) {
        for (uint32_t j = 0; j < segments; ++j) {
            const uint32_t a = at(i, j), b = at(i + 1, j), c = at(i + 1, j + 1), d = at(i, j + 1);
            const glm::vec3 outward =
                mesh.vertices[a].normal + mesh.vertices[b].normal + mesh.vertices[c].normal + mesh.vertices[d].normal;
            if (i != 0) push_facing(mesh, a, b, d, outward);          // the top ring's is degenerate
            if (i + 1 != rings) push_facing(mesh, b, c, d, outward);  // the bottom ring's too
        }
    }
    return mesh;
}

Scene make_furnace_scene() {
    Scene scene;
    scene.name = "furnace";
    scene.materials = {lambertian("albedo 0.5", glm::vec3(0.5f))};
    scene.spheres = {Sphere{glm::vec3(0.0f), 1.0f, 0}};
    scene.meshes = {tessellate_sphere(scene.spheres[0], 0, 64)};
    scene.camera.position = {0.0f, 0.0f, 4.0f};
    scene.camera.target = {0.0f, 0.0f, 0.0f};
    scene.camera.up = {0.0f, 1.0f, 0.0f};
    scene.camera.vertical_fov_degrees = 40.0f;
    scene.camera.near_plane = 0.01f;
    scene.camera.far_plane = 100.0f;
    scene.environment.radiance = glm::vec3(1.0f);
    scene.light.direction = glm::vec3(0.0f, 1.0f, 0.0f);
    scene.light.color = glm::vec3(1.0f);
    scene.light.intensity = 0.0f;
    scene.update_derived();
    return scene;
}

std::span<const std::string_view> builtin_scene_names() {
    return kBuiltinNames;
}

Result<Scene> make_builtin_scene(std::string_view name) {
    if (name == "cornell") return make_cornell_box_scene();
    if (name == "furnace") return make_furnace_scene();
    return make_error(ErrorCode::kNotFound,
                      "unknown built-in scene '" + std::string(name) + "': expected cornell or furnace");
}

}  // namespace himalaya::scene
