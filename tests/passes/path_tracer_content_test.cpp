// Path-tracer content on lavapipe: environment maps (background, irradiance, importance sampling
// with MIS), dielectrics (white furnace, energy), glTF material extensions.
#include <himalaya/scene/gpu_scene.h>

#include "passes/path_tracer_fixture.h"

#include <cmath>
#include <numbers>

using namespace himalaya;
using himalaya::test::ReferenceViewTest;

namespace {

constexpr float kPi = std::numbers::pi_v<float>;

// A smooth, strictly positive map: colour varies with longitude and latitude.
std::shared_ptr<scene::EnvironmentMap> smooth_map(uint32_t w, uint32_t h) {
    auto map = std::make_shared<scene::EnvironmentMap>();
    map->name = "smooth";
    map->width = w;
    map->height = h;
    map->rgb.resize(size_t(w) * h * 3);
    for (uint32_t y = 0; y < h; ++y) {
        for (uint32_t x = 0; x < w; ++x) {
            const float u = (float(x) + 0.5f) / float(w);
            const float v = (float(y) + 0.5f) / float(h);
            float* t = &map->rgb[(size_t(y) * w + x) * 3];
            t[0] = 1.0f + 0.5f * std::sin(2.0f * kPi * u);
            t[1] = 1.0f + 0.5f * std::cos(kPi * v);
            t[2] = 0.5f + u * (1.0f - v);
        }
    }
    return map;
}

// CPU bilinear lookup with the shader's conventions (x wraps, y clamps).
glm::vec3 lookup(const scene::EnvironmentMap& map, glm::vec3 map_dir) {
    const glm::vec2 uv = scene::environment_uv(map_dir);
    const float fx = uv.x * float(map.width) - 0.5f;
    const float fy = std::clamp(uv.y * float(map.height) - 0.5f, 0.0f, float(map.height - 1));
    const int x0 = int(std::floor(fx));
    const float tx = fx - float(x0);
    const uint32_t xa = uint32_t((x0 % int(map.width) + int(map.width)) % int(map.width));
    const uint32_t xb = (xa + 1) % map.width;
    const uint32_t ya = uint32_t(fy);
    const uint32_t yb = std::min(ya + 1, map.height - 1);
    const float ty = fy - float(ya);
    auto texel = [&](uint32_t x, uint32_t y) {
        const float* p = &map.rgb[(size_t(y) * map.width + x) * 3];
        return glm::vec3(p[0], p[1], p[2]);
    };
    return glm::mix(glm::mix(texel(xa, ya), texel(xb, ya), tx), glm::mix(texel(xa, yb), texel(xb, yb), tx), ty);
}

scene::Material lambert(glm::vec3 albedo) {
    scene::Material m;
    m.base_color = albedo;
    m.specular = 0.0f;
    return m;
}

// A square of half-size `half` in the plane y = 0, facing +y.
scene::Mesh ground(float half, uint32_t material) {
    scene::Mesh mesh;
    mesh.name = "ground";
    mesh.material = material;
    for (glm::vec2 c :
         {glm::vec2(-half, -half), glm::vec2(half, -half), glm::vec2(half, half), glm::vec2(-half, half)}) {
        scene::Vertex v;
        v.position = glm::vec3(c.x, 0.0f, c.y);
        v.normal = glm::vec3(0.0f, 1.0f, 0.0f);
        mesh.vertices.push_back(v);
    }
    mesh.indices = {0, 2, 1, 0, 3, 2};
    return mesh;
}

scene::Scene env_scene(std::shared_ptr<const scene::EnvironmentMap> map, float rotation, float intensity) {
    scene::Scene s;
    s.name = "environment";
    s.materials = {lambert(glm::vec3(1.0f))};
    s.environment.map = std::move(map);
    s.environment.rotation_degrees = rotation;
    s.environment.intensity = intensity;
    s.camera.position = {0.0f, 0.5f, 0.0f};
    s.camera.target = {1.0f, 0.7f, 0.3f};
    s.camera.vertical_fov_degrees = 90.0f;
    return s;
}

float mean(const base::HostImage& img, int channel) {
    double sum = 0.0;
    for (uint32_t y = 0; y < img.height; ++y) {
        for (uint32_t x = 0; x < img.width; ++x) sum += img.at(x, y, channel);
    }
    return float(sum / double(img.pixel_count()));
}

}  // namespace

TEST_F(ReferenceViewTest, EnvironmentOnlySceneShowsTheMapRotatedAndScaled) {
    auto map = smooth_map(64, 32);
    scene::Scene s = env_scene(map, 90.0f, 2.0f);
    s.update_derived();
    const uint32_t w = 24, h = 16;
    base::HostImage beauty, albedo;
    trace(s, w, h, 32, 1, &beauty, &albedo);
    const float aspect = float(w) / float(h);
    const float c = std::cos(glm::radians(90.0f)), sn = std::sin(glm::radians(90.0f));
    double worst = 0.0;
    for (uint32_t y = 0; y < h; ++y) {
        for (uint32_t x = 0; x < w; ++x) {
            const glm::vec2 screen(2.0f * (float(x) + 0.5f) / float(w) - 1.0f,
                                   1.0f - 2.0f * (float(y) + 0.5f) / float(h));
            const glm::vec3 d = s.camera.ray_direction(screen, aspect);
            const glm::vec3 m(c * d.x - sn * d.z, d.y, sn * d.x + c * d.z);  // R_y(-rotation) d
            const glm::vec3 expected = 2.0f * lookup(*map, m);
            for (int ch = 0; ch < 3; ++ch) {
                worst = std::max(worst, double(std::abs(beauty.at(x, y, ch) - expected[ch]) / expected[ch]));
            }
        }
    }
    // The pixel footprint averages a smooth map: a few tenths of a percent at most.
    EXPECT_LT(worst, 0.01) << "largest relative deviation from the map";
    // Without rotation the picture is different (the rotation is applied, and in this sense).
    scene::Scene unrotated = env_scene(map, 0.0f, 2.0f);
    base::HostImage other;
    trace(unrotated, w, h, 1, 1, &other);
    EXPECT_GT(std::abs(mean(other, 0) - mean(beauty, 0)), 0.05f);
}

TEST_F(ReferenceViewTest, DiffusePlaneUnderTheMapConvergesToItsIrradiance) {
    auto map = smooth_map(64, 32);
    scene::Scene s = env_scene(map, 30.0f, 1.0f);
    s.meshes = {ground(1000.0f, 0)};
    s.camera.position = {0.0f, 1.0f, 0.0f};
    s.camera.target = {0.0f, 0.0f, 0.0f};
    s.camera.up = {0.0f, 0.0f, -1.0f};
    s.camera.vertical_fov_degrees = 10.0f;
    s.update_derived();
    // E = integral over the upper hemisphere of L cos: the map texels (bilinear is the same to
    // well below the tolerance on this smooth map), rotation irrelevant for a horizontal plane.
    glm::dvec3 irradiance(0.0);
    for (uint32_t y = 0; y < map->height / 2; ++y) {
        const double theta = std::numbers::pi * (y + 0.5) / map->height;
        const double d_omega =
            (2.0 * std::numbers::pi / map->width) * (std::numbers::pi / map->height) * std::sin(theta);
        for (uint32_t x = 0; x < map->width; ++x) {
            const float* t = &map->rgb[(size_t(y) * map->width + x) * 3];
            irradiance += glm::dvec3(t[0], t[1], t[2]) * std::cos(theta) * d_omega;
        }
    }
    base::HostImage beauty;
    trace(s, 8, 8, 512, 3, &beauty);
    for (int ch = 0; ch < 3; ++ch) {
        const double expected = irradiance[ch] / std::numbers::pi;
        EXPECT_NEAR(mean(beauty, ch), expected, 0.01 * expected) << "channel " << ch;
    }
}

TEST_F(ReferenceViewTest, MisBsdfOnlyAndLightOnlyAgreeOnAnEnvLitScene) {
    // A map with a small, very bright spot (a sun) over a dim sky; a glossy sphere on a plane.
    auto map = smooth_map(128, 64);
    for (uint32_t y = 10; y < 16; ++y) {
        for (uint32_t x = 38; x < 44; ++x) {
            float* t = &map->rgb[(size_t(y) * map->width + x) * 3];
            t[0] = t[1] = t[2] = 40.0f;
        }
    }
    scene::Scene s = env_scene(map, 0.0f, 1.0f);
    scene::Material glossy;
    glossy.base_color = glm::vec3(0.8f, 0.6f, 0.4f);
    glossy.metallic = 1.0f;
    glossy.roughness = 0.4f;
    s.materials.push_back(glossy);
    s.meshes = {ground(50.0f, 0)};
    s.spheres = {scene::Sphere{glm::vec3(0.0f, 1.0f, 0.0f), 1.0f, 1}};
    s.camera.position = {0.0f, 2.0f, 5.0f};
    s.camera.target = {0.0f, 0.8f, 0.0f};
    s.camera.vertical_fov_degrees = 40.0f;
    s.update_derived();
    const uint32_t w = 24, h = 16, spp = 384;
    base::HostImage mis, bsdf_only, light_only;
    settings_.max_bounces = 4;
    trace(s, w, h, spp, 7, &mis);
    settings_.next_event_estimation = false;
    trace(s, w, h, spp, 8, &bsdf_only);
    settings_.next_event_estimation = true;
    settings_.light_sampling_only = true;
    trace(s, w, h, spp, 9, &light_only);
    for (int ch = 0; ch < 3; ++ch) {
        const float m = mean(mis, ch);
        EXPECT_NEAR(mean(bsdf_only, ch), m, 0.04f * m) << "channel " << ch;
        EXPECT_NEAR(mean(light_only, ch), m, 0.04f * m) << "channel " << ch;
    }
    // The strategies really differ in variance: MIS is far less noisy than BSDF sampling alone
    // on the sun-lit plane (so the switch is not a no-op).
    auto variance = [&](const base::HostImage& img) {
        double mu = mean(img, 1), v = 0.0;
        for (uint32_t y = 0; y < h; ++y) {
            for (uint32_t x = 0; x < w; ++x) v += (img.at(x, y, 1) - mu) * (img.at(x, y, 1) - mu);
        }
        return v;
    };
    EXPECT_LT(variance(mis), variance(bsdf_only));
}

// A lamp seen only through glass: a thin smooth pane (triangles) under a small downward lamp and
// a thin smooth glass ball (an analytic sphere: two walls) on the lit floor. Shadow rays pass
// through both (scene_trace_transmittance); MIS, BSDF sampling alone and light sampling alone must
// agree on the mean, which they do only if the pass-through keeps the last opaque vertex's pdf
// and origin and costs no bounce — and light sampling alone sees the lamp at all only through the
// shadow-transparent glass. A rough or textured pane stays opaque to shadow rays.
TEST_F(ReferenceViewTest, LampBehindThinGlassIsSeenByNextEventEstimation) {
    scene::Scene s;
    s.name = "thin glass";
    scene::Material glass;
    glass.base_color = glm::vec3(0.9f, 0.7f, 0.5f);
    glass.transmission = 1.0f;
    glass.roughness = 0.0f;
    glass.ior = 1.5f;
    glass.thin_walled = true;
    scene::Material lamp;
    lamp.base_color = glm::vec3(0.0f);
    lamp.emission = glm::vec3(20.0f);
    s.materials = {lambert(glm::vec3(0.8f)), glass, lamp};
    scene::Mesh pane = ground(0.6f, 1);
    for (scene::Vertex& v : pane.vertices) v.position.y = 0.8f;
    scene::Mesh light = ground(0.15f, 2);
    for (scene::Vertex& v : light.vertices) {
        v.position.y = 1.2f;
        v.normal = glm::vec3(0.0f, -1.0f, 0.0f);
    }
    light.indices = {0, 1, 2, 0, 2, 3};  // facing down
    s.meshes = {ground(20.0f, 0), pane, light};
    s.spheres = {scene::Sphere{glm::vec3(0.2f, 0.25f, 0.0f), 0.25f, 1}};
    s.camera.position = {0.0f, 0.5f, 1.6f};
    s.camera.target = {0.0f, 0.0f, 0.0f};
    s.camera.vertical_fov_degrees = 50.0f;
    s.update_derived();
    auto gpu = scene::flatten_scene(s);
    ASSERT_TRUE(gpu) << gpu.error().message;
    EXPECT_NE(gpu->materials[1].flags & scene::kGpuMaterialShadowTransparent, 0u);
    EXPECT_EQ(gpu->materials[0].flags & scene::kGpuMaterialShadowTransparent, 0u);
    EXPECT_EQ(gpu->header.flags, scene::kGpuSceneHasShadowTransparent);

    const uint32_t w = 16, h = 12, spp = 512;
    base::HostImage mis, mis2, bsdf_only, bsdf_only2, light_only;
    settings_.max_bounces = 3;
    trace(s, w, h, spp, 21, &mis);
    trace(s, w, h, spp, 25, &mis2);
    settings_.next_event_estimation = false;
    trace(s, w, h, spp, 22, &bsdf_only);
    trace(s, w, h, spp, 26, &bsdf_only2);
    settings_.next_event_estimation = true;
    settings_.light_sampling_only = true;
    trace(s, w, h, spp, 23, &light_only);
    settings_.light_sampling_only = false;
    for (int ch = 0; ch < 3; ++ch) {  // BSDF sampling alone is the noisy one: two renders' mean
        const float m = 0.5f * (mean(mis, ch) + mean(mis2, ch));
        EXPECT_GT(m, 0.02f) << "channel " << ch;
        EXPECT_NEAR(0.5f * (mean(bsdf_only, ch) + mean(bsdf_only2, ch)), m, 0.04f * m) << "channel " << ch;
        EXPECT_NEAR(mean(light_only, ch), m, 0.04f * m) << "channel " << ch;
    }
    // The glass's tint reaches the floor: red over blue as the tint.
    EXPECT_GT(mean(light_only, 0), 1.4f * mean(light_only, 2));
    // Noise (the difference of two renders): next-event estimation through the glass is what
    // removes most of it.
    auto noise = [&](const base::HostImage& a, const base::HostImage& b) {
        double v = 0.0;
        for (uint32_t y = 0; y < h; ++y) {
            for (uint32_t x = 0; x < w; ++x) v += std::pow(a.at(x, y, 1) - b.at(x, y, 1), 2.0);
        }
        return v;
    };
    EXPECT_LT(4.0 * noise(mis, mis2), noise(bsdf_only, bsdf_only2))
        << "BSDF-only / MIS noise " << noise(bsdf_only, bsdf_only2) / noise(mis, mis2);

    // A rough or textured pane is no shell to see through.
    s.materials[1].roughness = 0.3f;
    s.update_derived();
    auto rough = scene::flatten_scene(s);
    ASSERT_TRUE(rough);
    EXPECT_EQ(rough->materials[1].flags & scene::kGpuMaterialShadowTransparent, 0u);
    EXPECT_EQ(rough->header.flags, 0u);  // shadow rays take the any-hit walk
    s.materials[1].roughness = 0.0f;
    s.materials[1].transmission_texture = 0;
    s.textures.resize(1);
    s.textures[0].width = s.textures[0].height = 1;
    s.textures[0].rgba8 = {255, 255, 255, 255};
    s.textures[0].srgb = false;
    s.update_derived();
    auto textured = scene::flatten_scene(s);
    ASSERT_TRUE(textured) << textured.error().message;
    EXPECT_EQ(textured->materials[1].flags & scene::kGpuMaterialShadowTransparent, 0u);
}

class DielectricFurnace : public ReferenceViewTest, public ::testing::WithParamInterface<float> {};

TEST_P(DielectricFurnace, GlassSphereInAWhiteEnvironmentIsInvisible) {
    scene::Scene s = scene::make_furnace_scene();
    scene::Material& glass = s.materials[0];
    glass.base_color = glm::vec3(1.0f);
    glass.transmission = 1.0f;
    glass.roughness = GetParam();
    glass.ior = 1.5f;
    glass.thin_walled = false;
    s.update_derived();
    settings_.max_bounces = 64;
    const uint32_t w = 16, h = 16;
    base::HostImage beauty;
    trace(s, w, h, 1024, 11, &beauty);
    double sum = 0.0;
    int count = 0;
    for (uint32_t y = 4; y < 12; ++y) {  // inside the sphere's silhouette (radius 0.7 of the half-height)
        for (uint32_t x = 4; x < 12; ++x) {
            for (int c = 0; c < 3; ++c) {
                EXPECT_NEAR(beauty.at(x, y, c), 1.0f, 0.05f) << x << "," << y;  // Russian-roulette noise
                sum += beauty.at(x, y, c);
                ++count;
            }
        }
    }
    EXPECT_NEAR(sum / count, 1.0, 0.005) << "roughness " << GetParam();
}
INSTANTIATE_TEST_SUITE_P(SmoothAndRough, DielectricFurnace, ::testing::Values(0.0f, 0.3f, 1.0f));

TEST_F(ReferenceViewTest, EnergyNeverIncreasesThroughADielectric) {
    for (float roughness : {0.0f, 0.5f, 1.0f}) {
        for (bool thin : {false, true}) {
            scene::Scene s = scene::make_furnace_scene();
            scene::Material& glass = s.materials[0];
            glass.base_color = glm::vec3(1.0f);
            glass.transmission = 1.0f;
            glass.roughness = roughness;
            glass.ior = 1.8f;
            glass.thin_walled = thin;
            s.update_derived();
            settings_.max_bounces = 32;
            base::HostImage beauty;
            trace(s, 16, 16, 128, 5, &beauty);
            double sum = 0.0;
            for (uint32_t y = 4; y < 12; ++y) {
                for (uint32_t x = 4; x < 12; ++x) sum += beauty.at(x, y, 1);
            }
            EXPECT_LE(sum / 64.0, 1.005) << "roughness " << roughness << (thin ? " thin" : " volume");
            EXPECT_GT(sum / 64.0, 0.99) << "roughness " << roughness << (thin ? " thin" : " volume");
        }
    }
}

TEST_F(ReferenceViewTest, VolumeAttenuationFollowsBeersLaw) {
    // A smooth glass slab seen head-on with ior 1 (no refraction, no reflection): exactly
    // attenuation_color^(thickness / attenuation_distance).
    scene::Scene s = scene::make_furnace_scene();
    scene::Material& glass = s.materials[0];
    glass.base_color = glm::vec3(1.0f);
    glass.transmission = 1.0f;
    glass.roughness = 0.0f;
    glass.ior = 1.0f;
    glass.thin_walled = false;
    glass.attenuation_color = glm::vec3(0.5f, 0.25f, 1.0f);
    glass.attenuation_distance = 1.0f;
    s.update_derived();
    base::HostImage beauty;
    trace(s, 33, 33, 64, 2, &beauty);
    // The central pixel's rays cross the unit sphere along ~its diameter (2 units).
    EXPECT_NEAR(beauty.at(16, 16, 0), 0.25f, 0.01f);
    EXPECT_NEAR(beauty.at(16, 16, 1), 0.0625f, 0.005f);
    EXPECT_NEAR(beauty.at(16, 16, 2), 1.0f, 0.01f);
}

TEST(EnvironmentDistribution, SixteenKMapKeepsItsPrecision) {
    // 16384 x 8192 with one bright texel over a faint background: the bright texel holds a known
    // share of the distribution; sampling finds it and the pdf matches the CDF both ways.
    scene::EnvironmentMap map;
    map.width = 16384;
    map.height = 8192;
    map.rgb.assign(size_t(map.width) * map.height * 3, 1e-3f);
    const uint32_t bx = 12345, by = 2345;
    for (int c = 0; c < 3; ++c) map.rgb[(size_t(by) * map.width + bx) * 3 + c] = 1e4f;
    const scene::EnvironmentDistribution dist = scene::build_environment_distribution(map);
    ASSERT_TRUE(dist.sampleable);
    double total = 0.0;
    for (const auto& e : dist.marginal) total += e.probability;
    EXPECT_NEAR(total, 1.0, 1e-5);
    // The 3x3 neighbourhood of the bright texel carries weight 9 x 1e4 against ~1.34e8 x 1e-3 x
    // (2 / pi) for the rest: about 0.5 of the total.
    const double sin_b = std::sin(std::numbers::pi * (by + 0.5) / map.height);
    double background = 0.0;
    for (uint32_t y = 0; y < map.height; ++y) {
        background += std::sin(std::numbers::pi * (y + 0.5) / map.height) * map.width * 1e-3;
    }
    const double bright = 9.0 * 1e4 * sin_b;
    const double share = bright / (bright + background - 9.0 * 1e-3 * sin_b);
    uint32_t hits = 0;
    const uint32_t n = 20000;
    uint64_t state = 88172645463325252ull;
    auto next = [&] {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        return float(state >> 40) / float(1u << 24);
    };
    for (uint32_t i = 0; i < n; ++i) {
        float pdf = 0.0f;
        const glm::vec3 d = dist.sample(glm::vec2(next(), next()), &pdf);
        ASSERT_GT(pdf, 0.0f);
        EXPECT_NEAR(dist.pdf(d), pdf, 2e-3f * pdf);
        const glm::vec2 uv = scene::environment_uv(d);
        const int x = int(uv.x * float(map.width)), y = int(uv.y * float(map.height));
        if (std::abs(x - int(bx)) <= 1 && std::abs(y - int(by)) <= 1) ++hits;
    }
    EXPECT_NEAR(double(hits) / n, share, 0.02);
}

TEST_F(ReferenceViewTest, EmissiveTextureTransformSamplerModesAndNee) {
    // An emissive quad filling the view, textured 2x2 (red, green / blue, white), nearest: what
    // each pixel shows is the emission at its uv after the texture transform and the sampler's
    // wrap mode — and next-event estimation from a grey floor sees the same textured emission.
    scene::Scene s;
    s.name = "emissive texture";
    scene::Texture tex;
    tex.name = "quadrants";
    tex.width = 2;
    tex.height = 2;
    tex.rgba8 = {255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 255, 255, 255, 255};
    tex.nearest = true;
    tex.wrap_u = scene::TextureWrap::kClampToEdge;
    s.textures = {tex};
    scene::Material emitter;
    emitter.base_color = glm::vec3(0.0f);
    emitter.specular = 0.0f;
    emitter.emission = glm::vec3(3.0f);  // e.g. factor 1 × KHR_materials_emissive_strength 3
    emitter.emissive_texture = 0;
    // uv' = uv + (0.75, 0): the right three quarters of the quad read past u = 1, clamped.
    emitter.texture_transforms[size_t(scene::TextureSlot::kEmissive)].offset = glm::vec2(0.75f, 0.0f);
    s.materials = {emitter};
    scene::Mesh quad;
    quad.material = 0;
    for (glm::vec2 c : {glm::vec2(-1, -1), glm::vec2(1, -1), glm::vec2(1, 1), glm::vec2(-1, 1)}) {
        scene::Vertex v;
        v.position = glm::vec3(c, 0.0f);
        v.normal = glm::vec3(0, 0, 1);
        v.uv = glm::vec2((c.x + 1.0f) * 0.5f, (1.0f - c.y) * 0.5f);
        quad.vertices.push_back(v);
    }
    quad.indices = {0, 1, 2, 0, 2, 3};
    s.meshes = {quad};
    s.camera.position = {0.0f, 0.0f, 1.0f};
    s.camera.target = {0.0f, 0.0f, 0.0f};
    s.camera.vertical_fov_degrees = 60.0f;
    s.update_derived();
    base::HostImage beauty;
    trace(s, 16, 16, 4, 1, &beauty);
    // Left quarter (u' in [0.75, 1)): the right column (green on top, white below); the rest is
    // u' >= 1, clamped to the same column. With repeat it would wrap to red / blue.
    const float lin = 3.0f;
    EXPECT_NEAR(beauty.at(8, 2, 0), 0.0f, 1e-4f);
    EXPECT_NEAR(beauty.at(8, 2, 1), lin, 1e-3f);
    EXPECT_NEAR(beauty.at(14, 13, 0), lin, 1e-3f);
    EXPECT_NEAR(beauty.at(14, 13, 2), lin, 1e-3f);
    EXPECT_NEAR(beauty.at(1, 2, 1), lin, 1e-3f);

    // Repeat: u' in [1, 1.75) wraps to [0, 0.75): red on top at the right edge of the quad.
    s.textures[0].wrap_u = scene::TextureWrap::kRepeat;
    trace(s, 16, 16, 4, 1, &beauty);
    EXPECT_NEAR(beauty.at(14, 2, 0), lin, 1e-3f);
    EXPECT_NEAR(beauty.at(14, 2, 1), 0.0f, 1e-4f);

    // NEE weighs the textured emission, as the BSDF-hit estimator does: light-only and MIS agree
    // on a floor lit by the quad (now facing down, textured green only in the transform's window).
    s.textures[0].wrap_u = scene::TextureWrap::kClampToEdge;
    for (scene::Vertex& v : s.meshes[0].vertices) v.position = glm::vec3(v.position.x, 1.0f, -v.position.y);
    s.meshes[0].indices = {0, 2, 1, 0, 3, 2};
    for (scene::Vertex& v : s.meshes[0].vertices) v.normal = glm::vec3(0, -1, 0);
    s.materials.push_back(lambert(glm::vec3(0.5f)));
    s.meshes.push_back(ground(1.0f, 1));
    s.camera.position = {0.0f, 0.5f, 2.5f};
    s.camera.target = {0.0f, 0.2f, 0.0f};
    s.update_derived();
    base::HostImage mis, light_only;
    trace(s, 16, 16, 256, 4, &mis);
    settings_.light_sampling_only = true;
    trace(s, 16, 16, 256, 5, &light_only);
    for (int ch = 0; ch < 3; ++ch) {
        EXPECT_NEAR(mean(light_only, ch), mean(mis, ch), 0.04f * mean(mis, ch) + 1e-3f) << "channel " << ch;
    }
}
