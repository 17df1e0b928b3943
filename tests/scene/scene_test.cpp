#include <himalaya/scene/builtin_scenes.h>
#include <himalaya/scene/gpu_scene.h>
#include <himalaya/scene/scene.h>

#include <support/test_paths.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

using namespace himalaya::scene;
using namespace himalaya::base;  // NOLINT: test code
using himalaya::ErrorCode;

namespace {

bool contains(const std::string& s, const std::string& part) {
    return s.find(part) != std::string::npos;
}

glm::vec3 geometric_normal(const Triangle& t) {
    return glm::normalize(glm::cross(t.v1 - t.v0, t.v2 - t.v0));
}

// Material of the first surface a primary ray through `screen` meets.
int material_seen(const Scene& scene, const Bvh& bvh, const std::vector<TriangleRef>& refs, glm::vec2 screen) {
    Ray ray{scene.camera.position, scene.camera.ray_direction(screen, 1.0f)};
    auto hit = bvh.intersect(ray);
    if (!hit) return -1;
    return int(scene.meshes[refs[hit->triangle].mesh].material);
}

}  // namespace

TEST(Scene, CornellBoxMaterialsCameraAndLight) {
    const Scene scene = make_cornell_box_scene();
    ASSERT_TRUE(scene.validate()) << scene.validate().error().message;
    ASSERT_EQ(scene.materials.size(), 4u);
    EXPECT_EQ(scene.materials[0].base_color, glm::vec3(0.725f, 0.71f, 0.68f));
    EXPECT_EQ(scene.materials[1].base_color, glm::vec3(0.63f, 0.065f, 0.05f));
    EXPECT_EQ(scene.materials[2].base_color, glm::vec3(0.14f, 0.45f, 0.091f));
    EXPECT_EQ(scene.materials[3].emission, glm::vec3(17.0f, 12.0f, 4.0f));
    for (int m = 0; m < 3; ++m) {
        EXPECT_FALSE(scene.materials[m].is_emissive());
        EXPECT_EQ(scene.materials[m].metallic, 0.0f);
        EXPECT_EQ(scene.materials[m].roughness, 1.0f);
    }
    EXPECT_EQ(scene.camera.position, glm::vec3(278.0f, 273.0f, -800.0f));
    EXPECT_EQ(scene.camera.target, glm::vec3(278.0f, 273.0f, 0.0f));
    EXPECT_EQ(scene.camera.up, glm::vec3(0.0f, 1.0f, 0.0f));
    EXPECT_NEAR(scene.camera.vertical_fov_degrees, 39.3077f, 1e-3f);
    EXPECT_EQ(scene.environment.radiance, glm::vec3(0.0f));
    EXPECT_GT(scene.light.intensity, 0.0f);
    EXPECT_GT(scene.light.direction.y, 0.5f);  // from above
    EXPECT_TRUE(scene.spheres.empty());

    EXPECT_NEAR(scene.bounds.min.x, 0.0f, 1e-4f);
    EXPECT_NEAR(scene.bounds.max.x, 556.0f, 1e-3f);
    EXPECT_NEAR(scene.bounds.max.y, 548.8f, 1e-3f);
    EXPECT_NEAR(scene.bounds.max.z, 559.2f, 1e-3f);

    // 5 room quads + 2 × 5 block faces + the light = 16 quads.
    EXPECT_EQ(scene.triangle_count(), 32u);
    EXPECT_EQ(scene.traced_triangles().size(), 32u);
}

TEST(Scene, CornellBoxLightIsADownwardQuadUnderTheCeiling) {
    const Scene scene = make_cornell_box_scene();
    ASSERT_EQ(scene.emissive_triangles.size(), 2u);
    const auto refs = scene.traced_triangles();
    float area = 0.0f;
    for (const EmissiveTriangle& e : scene.emissive_triangles) {
        const Triangle t = scene.triangle(refs[e.triangle]);
        EXPECT_EQ(scene.meshes[refs[e.triangle].mesh].material, 3u);
        for (const glm::vec3& v : {t.v0, t.v1, t.v2}) EXPECT_FLOAT_EQ(v.y, 548.7f);
        EXPECT_LT(geometric_normal(t).y, -0.999f);  // emits downwards
        EXPECT_EQ(e.radiance, glm::vec3(17.0f, 12.0f, 4.0f));
        EXPECT_NEAR(e.power, 3.14159265f * luminance(e.radiance) * e.area, 1e-3f * e.power);
        area += e.area;
    }
    EXPECT_NEAR(area, 130.0f * 105.0f, 0.01f);
}

TEST(Scene, CornellBoxSurfacesFaceTheRoomAndRedIsOnTheLeft) {
    const Scene scene = make_cornell_box_scene();
    const auto refs = scene.traced_triangles();
    std::vector<Triangle> tris;
    tris.reserve(refs.size());
    for (const TriangleRef& r : refs) tris.push_back(scene.triangle(r));
    // Walls, floor and ceiling face the room's interior; shading normals agree with winding.
    for (size_t i = 0; i < refs.size(); ++i) {
        const Mesh& mesh = scene.meshes[refs[i].mesh];
        const glm::vec3 n = geometric_normal(tris[i]);
        const uint32_t* idx = &mesh.indices[size_t(refs[i].triangle) * 3];
        for (int k = 0; k < 3; ++k) EXPECT_GT(glm::dot(mesh.vertices[idx[k]].normal, n), 0.999f) << i;
    }
    auto bvh = Bvh::build(tris);
    ASSERT_TRUE(bvh);
    EXPECT_EQ(material_seen(scene, *bvh, refs, {-0.95f, 0.0f}), 1);  // red wall, left of the image
    EXPECT_EQ(material_seen(scene, *bvh, refs, {0.95f, 0.0f}), 2);   // green wall, right
    EXPECT_EQ(material_seen(scene, *bvh, refs, {0.0f, 0.85f}), 0);   // ceiling, near the top
    EXPECT_EQ(material_seen(scene, *bvh, refs, {0.0f, 0.72f}), 3);   // the light, below it
    // Every primary ray of the 1:1 image hits the box, and sees front faces (no gaps).
    for (int y = 0; y < 16; ++y) {
        for (int x = 0; x < 16; ++x) {
            const glm::vec2 screen((float(x) + 0.5f) / 8.0f - 1.0f, 1.0f - (float(y) + 0.5f) / 8.0f);
            Ray ray{scene.camera.position, scene.camera.ray_direction(screen, 1.0f)};
            auto hit = bvh->intersect(ray);
            ASSERT_TRUE(hit) << x << "," << y;
            EXPECT_LT(glm::dot(geometric_normal(tris[hit->triangle]), ray.direction), 0.0f) << x << "," << y;
        }
    }
}

TEST(Scene, FurnaceSphereEnvironmentAndCamera) {
    const Scene scene = make_furnace_scene();
    ASSERT_TRUE(scene.validate()) << scene.validate().error().message;
    ASSERT_EQ(scene.spheres.size(), 1u);
    EXPECT_EQ(scene.spheres[0].center, glm::vec3(0.0f));
    EXPECT_EQ(scene.spheres[0].radius, 1.0f);
    const Material& m = scene.materials[scene.spheres[0].material];
    EXPECT_EQ(m.base_color, glm::vec3(0.5f));
    EXPECT_EQ(m.metallic, 0.0f);
    EXPECT_FALSE(m.is_emissive());
    EXPECT_EQ(scene.environment.radiance, glm::vec3(1.0f));
    EXPECT_EQ(scene.camera.position, glm::vec3(0.0f, 0.0f, 4.0f));
    EXPECT_EQ(scene.camera.target, glm::vec3(0.0f));
    EXPECT_EQ(scene.camera.vertical_fov_degrees, 40.0f);
    EXPECT_EQ(scene.light.intensity, 0.0f);
    // The raster stand-in exists, the path tracer sees only the exact sphere.
    ASSERT_EQ(scene.meshes.size(), 1u);
    EXPECT_EQ(scene.meshes[0].analytic_sphere, 0);
    EXPECT_GT(scene.meshes[0].triangle_count(), 10000u);
    EXPECT_TRUE(scene.traced_triangles().empty());
    EXPECT_TRUE(scene.emissive_triangles.empty());
    EXPECT_NEAR(scene.bounds.min.x, -1.0f, 1e-6f);
    EXPECT_NEAR(scene.bounds.max.y, 1.0f, 1e-6f);
}

TEST(Scene, TessellatedSphereLiesOnTheSphereAndFacesOut) {
    const Sphere sphere{{1.0f, 2.0f, 3.0f}, 0.5f, 0};
    const Mesh mesh = tessellate_sphere(sphere, 0, 16);
    for (const Vertex& v : mesh.vertices) {
        EXPECT_NEAR(glm::length(v.position - sphere.center), 0.5f, 1e-5f);
        EXPECT_NEAR(glm::dot(v.normal, glm::normalize(v.position - sphere.center)), 1.0f, 1e-5f);
    }
    for (uint32_t t = 0; t < mesh.triangle_count(); ++t) {
        const size_t first = size_t(t) * 3;
        const glm::vec3 a = mesh.vertices[mesh.indices[first]].position;
        const glm::vec3 b = mesh.vertices[mesh.indices[first + 1]].position;
        const glm::vec3 c = mesh.vertices[mesh.indices[first + 2]].position;
        const glm::vec3 n = glm::cross(b - a, c - a);
        EXPECT_GT(glm::length(n), 0.0f) << t;
        EXPECT_GT(glm::dot(n, (a + b + c) / 3.0f - sphere.center), 0.0f) << t;
    }
    EXPECT_EQ(mesh.triangle_count(), 2u * 16u * 32u - 2u * 32u);
}

TEST(Scene, CameraConventions) {
    Camera camera;
    camera.position = {0.0f, 0.0f, 5.0f};
    camera.target = {0.0f, 0.0f, 0.0f};
    camera.vertical_fov_degrees = 90.0f;
    EXPECT_NEAR(glm::distance(camera.forward(), glm::vec3(0, 0, -1)), 0.0f, 1e-6f);
    EXPECT_NEAR(glm::distance(camera.right(), glm::vec3(1, 0, 0)), 0.0f, 1e-6f);
    EXPECT_NEAR(glm::distance(camera.image_up(), glm::vec3(0, 1, 0)), 0.0f, 1e-6f);
    EXPECT_NEAR(glm::distance(camera.ray_direction({0.0f, 0.0f}, 2.0f), camera.forward()), 0.0f, 1e-6f);
    // 90° vertical: the top edge is 45° up; the aspect widens x.
    EXPECT_NEAR(glm::distance(camera.ray_direction({0.0f, 1.0f}, 1.0f), glm::normalize(glm::vec3(0, 1, -1))), 0.0f,
                1e-6f);
    EXPECT_NEAR(glm::distance(camera.ray_direction({1.0f, 0.0f}, 2.0f), glm::normalize(glm::vec3(2, 0, -1))), 0.0f,
                1e-6f);
    // The projection agrees with ray_direction: a point up and right lands at the top-right of
    // Vulkan clip space (x > 0, y < 0 because row 0 is the top) with depth in [0, 1].
    const glm::mat4 vp = camera.projection_matrix(2.0f) * camera.view_matrix();
    const glm::vec3 point = camera.position + 3.0f * camera.ray_direction({0.5f, 0.5f}, 2.0f);
    const glm::vec4 clip = vp * glm::vec4(point, 1.0f);
    EXPECT_NEAR(clip.x / clip.w, 0.5f, 1e-5f);
    EXPECT_NEAR(clip.y / clip.w, -0.5f, 1e-5f);
    EXPECT_GT(clip.z / clip.w, 0.0f);
    EXPECT_LT(clip.z / clip.w, 1.0f);
}

TEST(Scene, LoadSceneByNameAndErrors) {
    auto cornell = load_scene("cornell");
    ASSERT_TRUE(cornell) << cornell.error().message;
    EXPECT_EQ(cornell->name, "cornell");
    auto furnace = load_scene("furnace");
    ASSERT_TRUE(furnace);
    EXPECT_EQ(furnace->name, "furnace");

    auto unknown = load_scene("sponza");
    ASSERT_FALSE(unknown);
    EXPECT_EQ(unknown.error().code, ErrorCode::kNotFound);
    EXPECT_TRUE(contains(unknown.error().message, "sponza"));
    EXPECT_TRUE(contains(unknown.error().message, "cornell"));
    EXPECT_TRUE(contains(unknown.error().message, "furnace"));

    const auto dir = himalaya::test::output_dir();
    auto missing = load_scene((dir / "missing.gltf").string());
    ASSERT_FALSE(missing);
    EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
    EXPECT_TRUE(contains(missing.error().message, "missing.gltf"));

    const auto obj = dir / "model.obj";
    std::ofstream(obj) << "v 0 0 0\n";
    auto unsupported = load_scene(obj.string());
    ASSERT_FALSE(unsupported);
    EXPECT_TRUE(contains(unsupported.error().message, "model.obj"));
    EXPECT_TRUE(contains(unsupported.error().message, ".gltf"));
}

TEST(Scene, ValidateNamesTheOffender) {
    Scene scene = make_cornell_box_scene();
    scene.meshes[1].indices[4] = 999;
    auto s = scene.validate();
    ASSERT_FALSE(s);
    EXPECT_TRUE(contains(s.error().message, "mesh 1")) << s.error().message;
    EXPECT_TRUE(contains(s.error().message, "999"));

    scene = make_cornell_box_scene();
    scene.meshes[0].material = 7;
    EXPECT_TRUE(contains(scene.validate().error().message, "material 7"));

    scene = make_cornell_box_scene();
    scene.meshes[2].vertices[0].position.x = std::numeric_limits<float>::infinity();
    EXPECT_TRUE(contains(scene.validate().error().message, "not finite"));

    scene = make_cornell_box_scene();
    scene.materials[0].base_color_texture = 0;
    EXPECT_TRUE(contains(scene.validate().error().message, "texture 0"));

    scene = make_cornell_box_scene();
    scene.camera.up = glm::vec3(0.0f, 0.0f, 1.0f);  // parallel to the view direction
    EXPECT_TRUE(contains(scene.validate().error().message, "camera"));

    scene = make_furnace_scene();
    scene.spheres[0].radius = 0.0f;
    EXPECT_TRUE(contains(scene.validate().error().message, "sphere 0"));
}

TEST(Scene, FlattenCornellBox) {
    const Scene scene = make_cornell_box_scene();
    auto gpu = flatten_scene(scene);
    ASSERT_TRUE(gpu) << gpu.error().message;
    const GpuSceneHeader& h = gpu->header;
    EXPECT_EQ(h.triangle_count, 32u);
    EXPECT_EQ(h.material_count, 4u);
    EXPECT_EQ(h.emissive_count, 2u);
    EXPECT_EQ(h.sphere_count, 0u);
    EXPECT_EQ(h.texture_count, 0u);
    EXPECT_EQ(h.node_count, gpu->nodes.size());
    EXPECT_GT(h.node_count, 1u);
    EXPECT_LE(h.bvh_depth, kBvhMaxDepth);
    EXPECT_EQ(h.environment_radiance, glm::vec4(0.0f));
    EXPECT_NEAR(h.ray_epsilon, 559.2f * 1e-5f, 1e-6f);
    EXPECT_EQ(gpu->spheres.size(), 1u);  // a dummy, count 0
    EXPECT_EQ(gpu->triangles.size(), 32u);
    EXPECT_EQ(gpu->attributes.size(), 32u);

    // Triangles are the scene's, in leaf order, with their materials and normals.
    const auto refs = scene.traced_triangles();
    ASSERT_EQ(gpu->triangle_source.size(), refs.size());
    for (size_t i = 0; i < refs.size(); ++i) {
        const Triangle t = scene.triangle(refs[gpu->triangle_source[i]]);
        const GpuTriangle& g = gpu->triangles[i];
        EXPECT_EQ(g.v0, t.v0);
        EXPECT_EQ(g.e1, t.v1 - t.v0);
        EXPECT_EQ(g.e2, t.v2 - t.v0);
        EXPECT_EQ(g.material, scene.meshes[refs[gpu->triangle_source[i]].mesh].material);
        EXPECT_EQ(g.flags, 0u);
        const glm::vec3 n = geometric_normal(t);
        for (int k = 0; k < 3; ++k) EXPECT_GT(glm::dot(glm::vec3(gpu->attributes[i].normal[k]), n), 0.999f);
        if (g.material == 3) {
            ASSERT_LT(g.emissive, 2u);
            EXPECT_EQ(gpu->emissive[g.emissive].triangle, i);
        } else {
            EXPECT_EQ(g.emissive, kGpuInvalidIndex);
        }
    }
    // Emitter CDF: equal halves of the light quad.
    EXPECT_NEAR(gpu->emissive[0].pdf + gpu->emissive[1].pdf, 1.0f, 1e-6f);
    EXPECT_NEAR(gpu->emissive[0].cdf, gpu->emissive[0].pdf, 1e-6f);
    EXPECT_EQ(gpu->emissive[1].cdf, 1.0f);
    EXPECT_NEAR(gpu->emissive[0].area + gpu->emissive[1].area, 13650.0f, 0.01f);
    EXPECT_NEAR(h.emissive_power, 3.14159265f * luminance({17, 12, 4}) * 13650.0f, 1.0f);
    // Materials.
    EXPECT_EQ(gpu->materials[1].base_color, glm::vec3(0.63f, 0.065f, 0.05f));
    EXPECT_EQ(gpu->materials[3].emission, glm::vec3(17, 12, 4));
    EXPECT_EQ(gpu->materials[0].base_color_texture, -1);
}

// Next-event estimation picks a light uniformly half the time, by power the other half: a "sun"
// (a far, huge, bright disc whose power is a million times the lamp's) still leaves the Cornell
// box's lamp a quarter of the samples, where power alone gave it a millionth.
TEST(Scene, EmitterSelectionMixesPowerAndOneShareEachLight) {
    Scene scene = make_cornell_box_scene();
    const uint32_t lamp_mesh = scene.emissive_triangles.at(0).mesh;
    Mesh sun = scene.meshes[lamp_mesh];
    for (Vertex& v : sun.vertices) v.position = v.position * 1000.0f + glm::vec3(0.0f, 1e6f, 0.0f);
    Material sun_material = scene.materials[3];
    sun_material.emission = glm::vec3(10.0f);
    sun.material = uint32_t(scene.materials.size());
    scene.materials.push_back(sun_material);
    scene.meshes.push_back(sun);
    scene.update_derived();
    ASSERT_EQ(scene.emissive_triangles.size(), 4u);
    auto gpu = flatten_scene(scene);
    ASSERT_TRUE(gpu) << gpu.error().message;
    ASSERT_EQ(gpu->emissive.size(), 4u);

    double power[2]{}, pdf[2]{}, total = 0.0;
    for (const EmissiveTriangle& e : scene.emissive_triangles) {
        power[e.mesh == lamp_mesh ? 0 : 1] += e.power;
        total += e.power;
    }
    ASSERT_GT(power[1], 1e5 * power[0]);
    float previous = 0.0f;
    std::vector<float> lamp_pdfs, sun_pdfs;
    for (const GpuEmissiveTriangle& g : gpu->emissive) {
        const bool lamp = gpu->triangles[g.triangle].material == 3u;
        pdf[lamp ? 0 : 1] += g.pdf;
        EXPECT_GE(g.cdf, previous);
        EXPECT_NEAR(g.cdf, previous + g.pdf, 1e-6f);
        previous = g.cdf;
        (lamp ? lamp_pdfs : sun_pdfs).push_back(g.pdf);
    }
    // Within a light by power (here by area: the radiance is uniform, the triangles halves of a quad).
    ASSERT_EQ(lamp_pdfs.size(), 2u);
    ASSERT_EQ(sun_pdfs.size(), 2u);
    EXPECT_NEAR(lamp_pdfs[0], lamp_pdfs[1], 1e-6f);
    EXPECT_NEAR(sun_pdfs[0], sun_pdfs[1], 1e-6f);
    EXPECT_EQ(previous, 1.0f);
    EXPECT_NEAR(pdf[0] + pdf[1], 1.0, 1e-6);
    const double share = kEmitterLightShare / 2.0;  // one of two lights
    EXPECT_NEAR(pdf[0], share + (1.0 - kEmitterLightShare) * power[0] / total, 1e-6);
    EXPECT_NEAR(pdf[1], share + (1.0 - kEmitterLightShare) * power[1] / total, 1e-6);
    EXPECT_GT(pdf[0], 0.24);
    EXPECT_NEAR(gpu->header.emissive_power, total, 1e-6 * total);

    // One light: exactly power sampling (what the Cornell box always had).
    auto single = flatten_scene(make_cornell_box_scene());
    ASSERT_TRUE(single);
    EXPECT_NEAR(single->emissive[0].pdf, 0.5f, 1e-6f);
}

TEST(Scene, FlattenedLayoutTraversesLikeTheBvh) {
    const Scene scene = make_cornell_box_scene();
    auto gpu = flatten_scene(scene);
    ASSERT_TRUE(gpu);
    const auto refs = scene.traced_triangles();
    std::vector<Triangle> tris;
    tris.reserve(refs.size());
    for (const TriangleRef& r : refs) tris.push_back(scene.triangle(r));
    auto bvh = Bvh::build(tris);
    ASSERT_TRUE(bvh);
    // Node i of the flattened array: implicit left child i + 1, right child `first`; leaf
    // ranges index the triangle buffer. Walk it exhaustively and compare with the CPU BVH.
    std::mt19937 rng(1);
    std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
    for (int i = 0; i < 300; ++i) {
        Ray ray{scene.camera.position, scene.camera.ray_direction({unit(rng), unit(rng)}, 1.0f)};
        std::optional<std::pair<float, uint32_t>> best;
        float closest = ray.t_max;
        std::vector<uint32_t> stack{0};
        while (!stack.empty()) {
            const uint32_t index = stack.back();
            stack.pop_back();
            const GpuBvhNode& n = gpu->nodes[index];
            if (n.count == 0) {
                stack.push_back(index + 1);
                stack.push_back(n.first);
                continue;
            }
            for (uint32_t t = n.first; t < n.first + n.count; ++t) {
                const GpuTriangle& g = gpu->triangles[t];
                Ray r = ray;
                r.t_max = closest;
                if (auto h = intersect_triangle(r, Triangle{g.v0, g.v0 + g.e1, g.v0 + g.e2})) {
                    closest = h->t;
                    best = std::make_pair(h->t, t);
                }
            }
        }
        auto reference = bvh->intersect(ray);
        ASSERT_EQ(best.has_value(), reference.has_value());
        if (!best) continue;
        EXPECT_NEAR(best->first, reference->t, 1e-3f);
        EXPECT_EQ(gpu->triangle_source[best->second], reference->triangle);
    }
}

TEST(Scene, FlattenFurnaceHasOnlyTheSphere) {
    auto gpu = flatten_scene(make_furnace_scene());
    ASSERT_TRUE(gpu) << gpu.error().message;
    EXPECT_EQ(gpu->header.node_count, 0u);
    EXPECT_EQ(gpu->header.triangle_count, 0u);
    EXPECT_EQ(gpu->header.emissive_count, 0u);
    EXPECT_EQ(gpu->header.emissive_power, 0.0f);
    EXPECT_EQ(gpu->header.sphere_count, 1u);
    EXPECT_EQ(gpu->header.environment_radiance, glm::vec4(1.0f, 1.0f, 1.0f, 0.0f));
    EXPECT_EQ(gpu->spheres[0].radius, 1.0f);
    EXPECT_EQ(gpu->spheres[0].material, 0u);
    EXPECT_EQ(gpu->materials[0].base_color, glm::vec3(0.5f));
    // Each array still backs a buffer.
    EXPECT_EQ(gpu->nodes.size(), 1u);
    EXPECT_EQ(gpu->triangles.size(), 1u);
    EXPECT_EQ(gpu->attributes.size(), 1u);
    EXPECT_EQ(gpu->emissive.size(), 1u);
}

TEST(Scene, FlattenIsDeterministic) {
    auto a = flatten_scene(make_cornell_box_scene());
    auto b = flatten_scene(make_cornell_box_scene());
    ASSERT_TRUE(a && b);
    ASSERT_EQ(a->nodes.size(), b->nodes.size());
    EXPECT_EQ(0, std::memcmp(a->nodes.data(), b->nodes.data(), a->nodes.size() * sizeof(GpuBvhNode)));
    EXPECT_EQ(0, std::memcmp(a->triangles.data(), b->triangles.data(), a->triangles.size() * sizeof(GpuTriangle)));
    EXPECT_EQ(0, std::memcmp(a->emissive.data(), b->emissive.data(), a->emissive.size() * sizeof(GpuEmissiveTriangle)));
}

TEST(Scene, GlslIncludeCompiles) {
    const std::string glslc = "glslc";
    if (himalaya::test::run_command(glslc + " --version") != 0) GTEST_SKIP() << "glslc not found";
    const auto dir = himalaya::test::output_dir();
    const auto shader = dir / "scene_include.comp";
    std::ofstream(shader) << R"(#version 460
#include "common/scene.glsl"
layout(local_size_x = 64) in;
layout(set = 0, binding = 0, std430) buffer Out { vec4 result[]; };
void main() {
    vec3 o = vec3(float(gl_GlobalInvocationID.x), 0.0, -5.0);
    vec3 d = vec3(0.1, 0.2, 1.0);
    SceneHit hit;
    vec4 r = vec4(0.0);
    if (scene_trace_closest(o, d, 0.0, 1e30, hit)) {
        SceneSurface s = scene_surface(o, d, hit);
        r.xyz = s.shading_normal + s.position + vec3(s.uv, 0.0) + scene_materials[s.material].base_color;
    }
    if (scene_trace_occluded(o, d, 0.0, 10.0)) r.w = 1.0;
    if (scene_header.emissive_count > 0u) {
        vec2 b;
        vec3 n;
        r.xyz += scene_sample_triangle(scene_emissive[scene_pick_emissive(0.5)].triangle, vec2(0.3), b, n);
    }
    result[gl_GlobalInvocationID.x] = r + vec4(scene_attributes[0].uv[0], 0.0, 0.0);
}
)";
    std::string output;
    const std::string command = glslc + " --target-env=vulkan1.3 -I \"" + std::string(HIMALAYA_SOURCE_DIR) +
                                "/shaders\" -fshader-stage=comp \"" + shader.string() + "\" -o \"" +
                                (dir / "scene_include.spv").string() + "\"";
    EXPECT_EQ(himalaya::test::run_command(command, &output), 0) << output;
}
