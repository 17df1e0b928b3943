// ForwardPass on lavapipe: the built-in scenes render sensibly (range, wall colours, emitter,
// background), single pixels match a CPU reference of forward.frag written independently of it,
// textures and debug modes behave, and recording across both frame-in-flight slots stays silent.
#include <himalaya/graph/frame_resources.h>
#include <himalaya/graph/gpu_transfer.h>
#include <himalaya/io/image_io.h>
#include <himalaya/passes/forward_pass.h>
#include <himalaya/rhi/commands.h>
#include <himalaya/scene/builtin_scenes.h>

#include "support/gpu_fixture.h"
#include "support/test_paths.h"

#include <glm/glm.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

using namespace himalaya;
using base::HostImage;

namespace {

constexpr VkFormat kColorFormat = VK_FORMAT_R16G16B16A16_SFLOAT;
constexpr VkFormat kDepthFormat = VK_FORMAT_D32_SFLOAT;
constexpr double kPi = std::numbers::pi;

glm::dvec3 pixel(const HostImage& img, uint32_t x, uint32_t y) {
    return {img.at(x, y, 0), img.at(x, y, 1), img.at(x, y, 2)};
}

// Mean colour of the pixels [x0, x1) × [y0, y1).
glm::dvec3 region_mean(const HostImage& img, uint32_t x0, uint32_t x1, uint32_t y0, uint32_t y1) {
    glm::dvec3 sum(0.0);
    for (uint32_t y = y0; y < y1; ++y) {
        for (uint32_t x = x0; x < x1; ++x) sum += pixel(img, x, y);
    }
    return sum / double((x1 - x0) * (y1 - y0));
}

void expect_near_rgb(const glm::dvec3& got, const glm::dvec3& want, double rel, const char* what) {
    for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(got[c], want[c], rel * std::abs(want[c]) + 2e-3) << what << " channel " << c;
    }
}

// --- CPU reference of forward.frag, in double precision ----------------------------------------

double srgb_to_linear(double c) {
    return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}

glm::dvec3 fresnel(const glm::dvec3& f0, double f90, double cos_theta) {
    return f0 + (glm::dvec3(f90) - f0) * std::pow(1.0 - std::clamp(cos_theta, 0.0, 1.0), 5.0);
}

double ggx(double n_h, double a) {
    const double d = n_h * n_h * (a * a - 1.0) + 1.0;
    return a * a / (kPi * d * d);
}

double smith(double n_x, double a) {
    return 2.0 * n_x / (n_x + std::sqrt(a * a + (1.0 - a * a) * n_x * n_x));
}

// Karis 2014 analytic fit of the GGX split-sum albedo.
glm::dvec3 specular_albedo(const glm::dvec3& f0, double f90, double roughness, double n_v) {
    const double rx = -roughness + 1.0;
    const double ry = -0.0275 * roughness + 0.0425;
    const double rz = -0.572 * roughness + 1.04;
    const double rw = 0.022 * roughness - 0.04;
    const double a004 = std::min(rx * rx, std::exp2(-9.28 * n_v)) * rx + ry;
    return f0 * (-1.04 * a004 + rz) + f90 * (1.04 * a004 + rw);
}

struct Shading {
    glm::dvec3 diffuse{0.0};  // Lambertian albedo
    glm::dvec3 f0{0.04};
    double f90 = 1.0;        // 1 for metals, the specular factor for dielectrics
    double alpha = 1.0;      // GGX alpha
    double roughness = 1.0;  // perceptual
    glm::dvec3 emission{0.0};
};

Shading make_shading(const glm::dvec3& base, double metallic, double roughness, const glm::dvec3& emission,
                     double specular = 1.0) {
    Shading s;
    s.diffuse = base * (1.0 - metallic);
    s.f0 = glm::mix(glm::dvec3(0.04 * specular), base, metallic);
    s.f90 = specular + (1.0 - specular) * metallic;
    s.alpha = std::max(roughness * roughness, 2e-3);
    s.roughness = roughness;
    s.emission = emission;
    return s;
}

struct Lobes {
    glm::dvec3 diffuse{0.0};
    glm::dvec3 specular{0.0};
};

// Radiance towards v from irradiance E arriving along l (E already cosine-weighted).
void reference_light(Lobes& out, const Shading& s, const glm::dvec3& n, const glm::dvec3& v, const glm::dvec3& l,
                     const glm::dvec3& irradiance, double alpha) {
    const double n_l = std::max(glm::dot(n, l), 1e-4);
    const double n_v = std::max(glm::dot(n, v), 1e-4);
    const glm::dvec3 h = glm::normalize(v + l);
    const glm::dvec3 f = fresnel(s.f0, s.f90, glm::dot(v, h));
    const double d = ggx(std::clamp(glm::dot(n, h), 0.0, 1.0), alpha);
    out.specular += f * (d * smith(n_v, alpha) * smith(n_l, alpha) / (4.0 * n_v * n_l)) * irradiance;
    out.diffuse += s.diffuse * (glm::dvec3(1.0) - f) * irradiance / kPi;
}

// ∫ cos θ dω over the part of the polygon `corners` (relative to the shading point) above the plane
// of n, by Lambert's formula; `mean` gets the mean of the clipped corners.
double projected_solid_angle(const std::vector<glm::dvec3>& corners, const glm::dvec3& n, glm::dvec3& mean) {
    std::vector<glm::dvec3> clipped;
    for (size_t i = 0; i < corners.size(); ++i) {
        const glm::dvec3 a = corners[i];
        const glm::dvec3 b = corners[(i + 1) % corners.size()];
        const double da = glm::dot(a, n);
        const double db = glm::dot(b, n);
        if (da >= 0.0) clipped.push_back(a);
        if ((da >= 0.0) != (db >= 0.0)) clipped.push_back(a + (b - a) * (da / (da - db)));
    }
    mean = glm::dvec3(0.0);
    if (clipped.size() < 3) return 0.0;
    double sum = 0.0;
    for (size_t i = 0; i < clipped.size(); ++i) {
        const glm::dvec3 a = glm::normalize(clipped[i]);
        const glm::dvec3 b = glm::normalize(clipped[(i + 1) % clipped.size()]);
        const glm::dvec3 c = glm::cross(a, b);
        const double s = glm::length(c);
        if (s > 0.0) sum += std::atan2(s, glm::dot(a, b)) / s * glm::dot(c, n);
        mean += clipped[i];
    }
    mean /= double(clipped.size());
    return 0.5 * std::abs(sum);
}

// One emissive triangle (v0, v1, v2 in world space, front = cross(v1 - v0, v2 - v0)) seen from x.
void reference_emitter(Lobes& out, const Shading& s, const glm::dvec3& x, const glm::dvec3& n, const glm::dvec3& v,
                       const std::array<glm::dvec3, 3>& tri, const glm::dvec3& radiance) {
    const glm::dvec3 en = glm::normalize(glm::cross(tri[1] - tri[0], tri[2] - tri[0]));
    if (!(glm::dot(en, x - tri[0]) > 0.0)) return;
    glm::dvec3 mean;
    const double psa = projected_solid_angle({tri[0] - x, tri[1] - x, tri[2] - x}, n, mean);
    if (!(psa > 0.0)) return;
    const glm::dvec3 l = glm::normalize(mean);
    const double solid_angle = std::min(psa / std::max(glm::dot(n, l), 0.05), 2.0 * kPi);
    const double alpha = std::sqrt(std::min(s.alpha * s.alpha + solid_angle / (4.0 * kPi), 1.0));
    reference_light(out, s, n, v, l, radiance * psa, alpha);
}

// Environment term: environment × (diffuse × (1 - S) + S).
Lobes reference_ambient(const Shading& s, const glm::dvec3& n, const glm::dvec3& v, const glm::dvec3& environment) {
    const glm::dvec3 sa = specular_albedo(s.f0, s.f90, s.roughness, std::max(glm::dot(n, v), 0.0));
    return {environment * s.diffuse * (glm::dvec3(1.0) - sa), environment * sa};
}

// --- scenes -------------------------------------------------------------------------------------

// The white furnace with a coloured, partly metallic material, a directional light and a tinted
// environment: every term of the shading at the sphere's front pole.
scene::Scene lit_furnace() {
    scene::Scene scene = scene::make_furnace_scene();
    scene::Material& m = scene.materials[0];
    m.base_color = {0.8f, 0.5f, 0.2f};
    m.metallic = 0.25f;
    m.roughness = 0.5f;
    scene.light.direction = glm::normalize(glm::vec3(0.3f, 0.5f, 1.0f));
    scene.light.color = {1.0f, 0.9f, 0.7f};
    scene.light.intensity = 2.0f;
    scene.environment.radiance = {0.2f, 0.3f, 0.4f};
    scene.update_derived();
    return scene;
}

scene::Vertex vertex(glm::vec3 p, glm::vec3 n, glm::vec2 uv, glm::vec4 tangent = glm::vec4(0.0f)) {
    return scene::Vertex{p, n, uv, tangent};
}

// A large grey floor (y = 0, facing +y) under a 1 × 1 emissive square at y = 1 facing down; no
// directional light, black environment; the camera looks at (1.2, 0, 0.4), off the square's shadow.
scene::Scene emitter_over_floor() {
    scene::Scene scene;
    scene.name = "emitter over floor";
    scene::Material floor;
    floor.name = "floor";
    floor.base_color = {0.5f, 0.6f, 0.7f};
    floor.roughness = 0.7f;
    scene::Material lamp;
    lamp.name = "lamp";
    lamp.base_color = glm::vec3(0.0f);
    lamp.emission = {4.0f, 3.0f, 2.0f};
    scene.materials = {floor, lamp};
    scene::Mesh f;
    f.name = "floor";
    f.material = 0;
    const glm::vec3 up(0.0f, 1.0f, 0.0f);
    f.vertices = {vertex({-10, 0, -10}, up, {0, 0}), vertex({-10, 0, 10}, up, {0, 1}), vertex({10, 0, 10}, up, {1, 1}),
                  vertex({10, 0, -10}, up, {1, 0})};
    f.indices = {0, 1, 2, 0, 2, 3};  // counter-clockwise seen from +y
    scene::Mesh l;
    l.name = "lamp";
    l.material = 1;
    const glm::vec3 down(0.0f, -1.0f, 0.0f);
    l.vertices = {vertex({-0.5f, 1, -0.5f}, down, {0, 0}), vertex({0.5f, 1, -0.5f}, down, {1, 0}),
                  vertex({0.5f, 1, 0.5f}, down, {1, 1}), vertex({-0.5f, 1, 0.5f}, down, {0, 1})};
    l.indices = {0, 1, 2, 0, 2, 3};  // counter-clockwise seen from -y
    scene.meshes = {f, l};
    scene.camera.position = {1.5f, 1.2f, 2.5f};
    scene.camera.target = {1.2f, 0.0f, 0.4f};
    scene.camera.vertical_fov_degrees = 50.0f;
    scene.camera.near_plane = 0.01f;
    scene.camera.far_plane = 100.0f;
    scene.light.intensity = 0.0f;
    scene.update_derived();
    return scene;
}

scene::Texture solid_texture(std::string name, std::array<uint8_t, 4> rgba, bool srgb) {
    scene::Texture t;
    t.name = std::move(name);
    t.width = 2;
    t.height = 2;
    t.srgb = srgb;
    for (int i = 0; i < 4; ++i) t.rgba8.insert(t.rgba8.end(), rgba.begin(), rgba.end());
    return t;
}

// One quad facing the camera (+z) with base colour, metallic-roughness, normal and emissive
// textures, each uniform; tangent +x. Environment 0.25, no directional light.
scene::Scene textured_quad() {
    scene::Scene scene;
    scene.name = "textured quad";
    scene.textures = {solid_texture("base", {200, 100, 50, 255}, true), solid_texture("mr", {0, 128, 51, 255}, false),
                      solid_texture("normal", {218, 128, 218, 255}, false),  // (0.71, 0, 0.71): tilted towards +x
                      solid_texture("emissive", {64, 128, 255, 255}, true)};
    scene::Material m;
    m.name = "textured";
    m.base_color = {1.0f, 1.0f, 1.0f};
    m.metallic = 1.0f;
    m.roughness = 1.0f;
    m.emission = {0.5f, 0.5f, 0.5f};
    m.base_color_texture = 0;
    m.metallic_roughness_texture = 1;
    m.normal_texture = 2;
    m.emissive_texture = 3;
    scene.materials = {m};
    scene::Mesh q;
    q.name = "quad";
    q.has_tangents = true;
    const glm::vec3 n(0.0f, 0.0f, 1.0f);
    const glm::vec4 t(1.0f, 0.0f, 0.0f, 1.0f);
    q.vertices = {vertex({-1, -1, 0}, n, {0, 1}, t), vertex({1, -1, 0}, n, {1, 1}, t), vertex({1, 1, 0}, n, {1, 0}, t),
                  vertex({-1, 1, 0}, n, {0, 0}, t)};
    q.indices = {0, 1, 2, 0, 2, 3};
    scene.meshes = {q};
    scene.camera.position = {0.0f, 0.0f, 3.0f};
    scene.camera.target = {0.0f, 0.0f, 0.0f};
    scene.camera.vertical_fov_degrees = 60.0f;
    scene.environment.radiance = glm::vec3(0.25f);
    scene.light.intensity = 0.0f;
    scene.update_derived();
    return scene;
}

}  // namespace

class ForwardPassTest : public test::GpuTest {
protected:
    // Releases the pass and its targets before the fixture destroys the context.
    void TearDown() override {
        color_.reset();
        depth_.reset();
        pass_.reset();
        resources_.reset();
        GpuTest::TearDown();
    }

    // A FrameResources, a ForwardPass of `scene` and w × h colour + depth targets.
    bool setup(const scene::Scene& scene, uint32_t width, uint32_t height) {
        scene_ = scene;
        auto resources = graph::FrameResources::create(ctx());
        EXPECT_TRUE(resources) << resources.error().message;
        if (!resources) return false;
        resources_ = std::move(*resources);
        auto pass = passes::ForwardPass::create(ctx(), *resources_, scene);
        EXPECT_TRUE(pass) << pass.error().message;
        if (!pass) return false;
        pass_ = std::move(*pass);
        auto color = rhi::Image::create(
            ctx(), {width, height, kColorFormat,
                    VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT | VK_IMAGE_USAGE_SAMPLED_BIT,
                    "hdr_color"});
        const VkImageUsageFlags depth_usage = VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT;
        auto depth = rhi::Image::create(ctx(), {width, height, kDepthFormat, depth_usage, "depth"});
        EXPECT_TRUE(color && depth);
        if (!color || !depth) return false;
        color_ = std::move(*color);
        depth_ = std::move(*depth);
        return true;
    }

    graph::ImportedImage color_image() const {
        return {color_.handle(), color_.view(), color_.format(), color_.extent()};
    }

    // Adds the forward pass of slot `slot` to `graph` with globals from make_scene_uniforms.
    void add_forward(graph::RenderGraph& graph, uint32_t slot, uint32_t debug_mode) {
        graph::GlobalUniforms globals = passes::make_scene_uniforms(scene_, color_.extent(), 1.0f);
        globals.debug_render_mode = debug_mode;
        resources_->update_globals(slot, globals);
        graph::FrameContext frame;
        resources_->fill(frame, slot);
        const graph::ImportOptions discard{false, std::nullopt};
        const graph::ImageId color = graph.import_image("hdr_color", color_image(), color_state_, discard);
        const graph::ImportedImage depth_image{depth_.handle(), depth_.view(), kDepthFormat, depth_.extent(),
                                               VK_IMAGE_ASPECT_DEPTH_BIT};
        const graph::ImageId depth = graph.import_image("depth", depth_image, depth_state_, discard);
        frame.hdr_color = color;
        pass_->record(graph, frame, color, depth);
    }

    HostImage download() {
        auto bytes = graph::download_texels(ctx(), color_image(), color_state_);
        EXPECT_TRUE(bytes) << bytes.error().message;
        if (!bytes) return {};
        auto img = graph::unpack_texels(bytes->data(), color_.extent().width, color_.extent().height, kColorFormat);
        EXPECT_TRUE(img) << img.error().message;
        return img ? std::move(*img) : HostImage{};
    }

    // Renders once (one-time submit, slot 0) and reads the result back.
    HostImage render(uint32_t debug_mode = 0) {
        graph::RenderGraph graph(&ctx());
        add_forward(graph, 0, debug_mode);
        const Status compiled = graph.compile();
        EXPECT_TRUE(compiled) << compiled.error().message;
        if (!compiled) return {};
        const Status submitted = rhi::one_time_submit(ctx(), [&](VkCommandBuffer cmd) { graph.execute(cmd); });
        EXPECT_TRUE(submitted) << submitted.error().message;
        return download();
    }

    // Writes `img` under the test output folder when the test has failed.
    void save_on_failure(const HostImage& img, const char* name) {
        if (!HasFailure() || img.empty()) return;
        HostImage rgb(img.width, img.height, 3);
        for (size_t i = 0; i < img.pixel_count(); ++i) {
            for (int c = 0; c < 3; ++c) rgb.pixels[i * 3 + c] = img.pixels[i * 4 + c];
        }
        const auto path = test::output_dir() / name;
        const Status written = io::write_image(path, rgb);
        ADD_FAILURE() << (written ? "wrote " + path.string()
                                  : "cannot write " + path.string() + ": " + written.error().message);
    }

    static void expect_finite_non_negative(const HostImage& img) {
        for (size_t i = 0; i < img.pixels.size(); ++i) {
            ASSERT_TRUE(std::isfinite(img.pixels[i])) << "value " << i;
            ASSERT_GE(img.pixels[i], 0.0f) << "value " << i;
        }
    }

    scene::Scene scene_;
    std::unique_ptr<graph::FrameResources> resources_;
    std::unique_ptr<passes::ForwardPass> pass_;
    rhi::Image color_;
    rhi::Image depth_;
    graph::ResourceState color_state_;
    graph::ResourceState depth_state_;
};

TEST_F(ForwardPassTest, SceneUniformsComeFromCameraLightAndEnvironment) {
    const scene::Scene scene = scene::make_cornell_box_scene();
    const graph::GlobalUniforms g = passes::make_scene_uniforms(scene, {200, 100}, 2.0f);
    const glm::mat4 vp = scene.camera.projection_matrix(2.0f) * scene.camera.view_matrix();
    for (int c = 0; c < 4; ++c) {
        for (int r = 0; r < 4; ++r) EXPECT_FLOAT_EQ(g.view_projection[c][r], vp[c][r]);
    }
    EXPECT_EQ(g.camera_position_and_exposure, glm::vec4(scene.camera.position, 2.0f));
    EXPECT_EQ(g.light_direction, glm::vec4(glm::normalize(scene.light.direction), scene.light.intensity));
    EXPECT_EQ(glm::vec3(g.light_color), scene.light.color);
    EXPECT_EQ(glm::vec3(g.environment_color), scene.environment.radiance);
    EXPECT_EQ(g.screen_size, glm::vec4(200.0f, 100.0f, 1.0f / 200.0f, 1.0f / 100.0f));
    EXPECT_EQ(g.debug_render_mode, 0u);
    // The camera's target projects to the image centre at a depth inside (0, 1).
    const glm::vec4 clip = g.view_projection * glm::vec4(scene.camera.target, 1.0f);
    EXPECT_NEAR(clip.x / clip.w, 0.0f, 1e-6f);
    EXPECT_NEAR(clip.y / clip.w, 0.0f, 1e-6f);
    EXPECT_GT(clip.z / clip.w, 0.0f);
    EXPECT_LT(clip.z / clip.w, 1.0f);
}

TEST_F(ForwardPassTest, CornellBoxHasRedAndGreenWallsTheLampAndARealisticRange) {
    ASSERT_TRUE(setup(scene::make_cornell_box_scene(), 96, 96));
    EXPECT_EQ(pass_->emitter_count(), 2u);  // the lamp quad
    const HostImage img = render();
    ASSERT_FALSE(img.empty());
    expect_finite_non_negative(img);
    double sum = 0.0;
    float max_value = 0.0f;
    for (size_t i = 0; i < img.pixel_count(); ++i) {
        for (int c = 0; c < 3; ++c) {
            sum += img.pixels[i * 4 + c];
            max_value = std::max(max_value, img.pixels[i * 4 + c]);
        }
    }
    const double mean = sum / double(img.pixel_count() * 3);
    EXPECT_GT(mean, 0.01);
    EXPECT_LT(max_value, 100.0f);
    // The red wall is on the left of the picture (x = 556 mm), the green one on the right.
    const glm::dvec3 red = region_mean(img, 5, 16, 40, 56);
    const glm::dvec3 green = region_mean(img, 80, 91, 40, 56);
    EXPECT_GT(red.r, 0.02);
    EXPECT_GT(red.r, 3.0 * std::max(red.g, red.b)) << red.r << " " << red.g << " " << red.b;
    EXPECT_GT(green.g, 0.02);
    EXPECT_GT(green.g, 1.5 * std::max(green.r, green.b)) << green.r << " " << green.g << " " << green.b;
    // The lamp (centre top) shows its emission, the brightest radiance in the picture.
    expect_near_rgb(pixel(img, 48, 13), {17.0, 12.0, 4.0}, 0.01, "lamp");
    EXPECT_NEAR(max_value, 17.0f, 0.1f);
    // The floor under the lamp is lit (directional light + lamp), white-ish.
    const glm::dvec3 floor = region_mean(img, 44, 52, 88, 94);
    EXPECT_GT(floor.r, 0.1);
    save_on_failure(img, "cornell_forward.exr");
}

TEST_F(ForwardPassTest, FurnaceBackgroundIsTheEnvironmentAndTheSphereIsShaded) {
    ASSERT_TRUE(setup(scene::make_furnace_scene(), 96, 96));
    EXPECT_EQ(pass_->emitter_count(), 0u);
    const HostImage img = render();
    ASSERT_FALSE(img.empty());
    expect_finite_non_negative(img);
    for (uint32_t corner : {0u, 95u}) {
        EXPECT_EQ(pixel(img, corner, corner), glm::dvec3(1.0)) << "corner " << corner;
        EXPECT_EQ(img.at(corner, corner, 3), 1.0f);
    }
    const glm::dvec3 centre = pixel(img, 48, 48);
    EXPECT_GT(std::abs(centre.r - 1.0), 0.1);
    // Albedo 0.5, rough dielectric under radiance 1: about half the environment comes back.
    EXPECT_NEAR(centre.r, 0.5, 0.05);
    save_on_failure(img, "furnace_forward.exr");
}

TEST_F(ForwardPassTest, SpherePoleMatchesCpuReference) {
    // 97 × 97: the centre pixel's sample lies exactly on the image centre, where the sphere's
    // tessellation has a vertex at (0, 0, 1) with normal +z facing the camera.
    const scene::Scene scene = lit_furnace();
    ASSERT_TRUE(setup(scene, 97, 97));
    const scene::Material& m = scene.materials[0];
    const Shading s = make_shading(glm::dvec3(m.base_color), m.metallic, m.roughness, glm::dvec3(0.0), m.specular);
    const glm::dvec3 x(0.0, 0.0, 1.0);
    const glm::dvec3 n(0.0, 0.0, 1.0);
    const glm::dvec3 v = glm::normalize(glm::dvec3(scene.camera.position) - x);
    const glm::dvec3 l = glm::normalize(glm::dvec3(scene.light.direction));
    Lobes direct;
    reference_light(direct, s, n, v, l, glm::dvec3(scene.light.color) * double(scene.light.intensity) * glm::dot(n, l),
                    s.alpha);
    const Lobes ambient = reference_ambient(s, n, v, glm::dvec3(scene.environment.radiance));

    const HostImage full = render(0);
    const HostImage diffuse = render(1);
    const HostImage specular = render(2);
    const HostImage indirect = render(3);
    const HostImage normal = render(4);
    ASSERT_FALSE(full.empty() || diffuse.empty() || specular.empty() || indirect.empty() || normal.empty());
    expect_near_rgb(pixel(full, 48, 48), direct.diffuse + direct.specular + ambient.diffuse + ambient.specular, 3e-3,
                    "full");
    expect_near_rgb(pixel(diffuse, 48, 48), direct.diffuse + ambient.diffuse, 3e-3, "diffuse only");
    expect_near_rgb(pixel(specular, 48, 48), direct.specular + ambient.specular, 3e-3, "specular only");
    expect_near_rgb(pixel(indirect, 48, 48), ambient.diffuse + ambient.specular, 3e-3, "indirect only");
    expect_near_rgb(pixel(normal, 48, 48), {0.5, 0.5, 1.0}, 1e-3, "normal");
    save_on_failure(full, "lit_furnace_forward.exr");
}

TEST_F(ForwardPassTest, EmitterLightMatchesCpuReferenceAndQuadrature) {
    // Lambert's polygon formula against brute-force integration of cos θ cos θ' / d² over the lamp.
    {
        const glm::dvec3 x(1.2, 0.0, 0.4);
        const glm::dvec3 n(0.0, 1.0, 0.0);
        glm::dvec3 mean;
        const double psa = projected_solid_angle({glm::dvec3(-0.5, 1, -0.5) - x, glm::dvec3(0.5, 1, -0.5) - x,
                                                  glm::dvec3(0.5, 1, 0.5) - x, glm::dvec3(-0.5, 1, 0.5) - x},
                                                 n, mean);
        const int steps = 400;
        double quadrature = 0.0;
        for (int i = 0; i < steps; ++i) {
            for (int j = 0; j < steps; ++j) {
                const glm::dvec3 p(-0.5 + (i + 0.5) / steps, 1.0, -0.5 + (j + 0.5) / steps);
                const glm::dvec3 d = p - x;
                const double r2 = glm::dot(d, d);
                const double cos_x = d.y / std::sqrt(r2);
                quadrature += cos_x * cos_x / r2 / (double(steps) * steps);  // cos at the lamp = d.y / r too
            }
        }
        EXPECT_NEAR(psa, quadrature, 1e-5 * quadrature + 1e-7);
    }

    // 97 × 97: the centre pixel sees exactly the camera target on the floor.
    const scene::Scene scene = emitter_over_floor();
    ASSERT_TRUE(setup(scene, 97, 97));
    EXPECT_EQ(pass_->emitter_count(), 2u);
    const scene::Material& m = scene.materials[0];
    const Shading s = make_shading(glm::dvec3(m.base_color), m.metallic, m.roughness, glm::dvec3(0.0), m.specular);
    const glm::dvec3 x(scene.camera.target);
    const glm::dvec3 n(0.0, 1.0, 0.0);
    const glm::dvec3 v = glm::normalize(glm::dvec3(scene.camera.position) - x);
    Lobes direct;
    const scene::Mesh& lamp = scene.meshes[1];
    for (size_t t = 0; t < lamp.indices.size(); t += 3) {
        const std::array<glm::dvec3, 3> tri = {glm::dvec3(lamp.vertices[lamp.indices[t]].position),
                                               glm::dvec3(lamp.vertices[lamp.indices[t + 1]].position),
                                               glm::dvec3(lamp.vertices[lamp.indices[t + 2]].position)};
        reference_emitter(direct, s, x, n, v, tri, glm::dvec3(scene.materials[1].emission));
    }
    const HostImage img = render();
    ASSERT_FALSE(img.empty());
    expect_finite_non_negative(img);
    expect_near_rgb(pixel(img, 48, 48), direct.diffuse + direct.specular, 3e-3, "floor lit by the lamp");
    EXPECT_GT(direct.diffuse.r, 0.05);
    save_on_failure(img, "emitter_forward.exr");
}

TEST_F(ForwardPassTest, TexturesAndMaterialDebugModes) {
    const scene::Scene scene = textured_quad();
    ASSERT_TRUE(setup(scene, 33, 33));
    const HostImage full = render(0);
    const HostImage normal = render(4);
    const HostImage metallic = render(5);
    const HostImage roughness = render(6);
    const HostImage ao = render(7);
    ASSERT_FALSE(full.empty() || normal.empty() || metallic.empty() || roughness.empty() || ao.empty());
    for (const HostImage* img : {&normal, &metallic, &roughness, &ao}) {
        for (float value : img->pixels) {
            ASSERT_GE(value, 0.0f);
            ASSERT_LE(value, 1.0f);
        }
    }
    // Texel values as the shader sees them: UNORM, sRGB decoded where flagged, factors applied.
    const glm::dvec3 base(srgb_to_linear(200 / 255.0), srgb_to_linear(100 / 255.0), srgb_to_linear(50 / 255.0));
    const double metal = 51 / 255.0;
    const double rough = 128 / 255.0;
    const glm::dvec3 emission =
        0.5 * glm::dvec3(srgb_to_linear(64 / 255.0), srgb_to_linear(128 / 255.0), srgb_to_linear(1.0));
    const glm::dvec3 tn(218 / 255.0 * 2.0 - 1.0, 128 / 255.0 * 2.0 - 1.0, 218 / 255.0 * 2.0 - 1.0);
    // Tangent +x, bitangent = cross(n, t) = +y, normal +z.
    const glm::dvec3 mapped = glm::normalize(glm::dvec3(tn.x, tn.y, tn.z));
    expect_near_rgb(pixel(metallic, 16, 16), glm::dvec3(metal), 2e-3, "metallic");
    expect_near_rgb(pixel(roughness, 16, 16), glm::dvec3(rough), 2e-3, "roughness");
    expect_near_rgb(pixel(ao, 16, 16), glm::dvec3(1.0), 0.0, "ao");
    expect_near_rgb(pixel(normal, 16, 16), 0.5 * mapped + 0.5, 2e-3, "normal");
    // Background in the passthrough modes is the environment too.
    expect_near_rgb(pixel(ao, 0, 0), glm::dvec3(0.25), 0.0, "background");

    const Shading s = make_shading(base, metal, rough, emission);
    const glm::dvec3 x(0.0, 0.0, 0.0);
    const glm::dvec3 v = glm::normalize(glm::dvec3(scene.camera.position) - x);
    const Lobes ambient = reference_ambient(s, mapped, v, glm::dvec3(scene.environment.radiance));
    expect_near_rgb(pixel(full, 16, 16), ambient.diffuse + ambient.specular + emission, 3e-3, "full");
    save_on_failure(full, "textured_forward.exr");
}

TEST_F(ForwardPassTest, RecordingAcrossBothFrameSlotsIsSilentAndStable) {
    ASSERT_TRUE(setup(scene::make_cornell_box_scene(), 64, 64));
    const HostImage once = render();
    ASSERT_FALSE(once.empty());
    auto ring = rhi::FrameRing::create(ctx());
    ASSERT_TRUE(ring) << ring.error().message;
    graph::RenderGraph graph(&ctx());
    std::array<bool, rhi::kMaxFramesInFlight> seen{};
    for (int frame = 0; frame < 4; ++frame) {
        auto cmd = ring->begin();
        ASSERT_TRUE(cmd) << cmd.error().message;
        const uint32_t slot = ring->frame_index();
        seen[slot] = true;
        graph.reset();
        add_forward(graph, slot, 0);
        ASSERT_TRUE(graph.compile());
        graph.execute(*cmd);
        ASSERT_TRUE(ring->submit());
    }
    EXPECT_TRUE(std::all_of(seen.begin(), seen.begin() + ctx().frames_in_flight(), [](bool b) { return b; }));
    ASSERT_TRUE(ctx().wait_idle());
    const HostImage last = download();
    ASSERT_EQ(last.pixels.size(), once.pixels.size());
    for (size_t i = 0; i < once.pixels.size(); ++i) ASSERT_EQ(last.pixels[i], once.pixels[i]) << "value " << i;
    EXPECT_EQ(ctx().validation_message_count(), 0u) << ctx().last_validation_message();
}

TEST_F(ForwardPassTest, SetSceneReplacesGeometryAndRejectsInvalidScenes) {
    ASSERT_TRUE(setup(scene::make_furnace_scene(), 32, 32));
    scene::Scene broken = scene::make_furnace_scene();
    broken.meshes[0].material = 7;
    EXPECT_FALSE(pass_->set_scene(broken));
    ASSERT_TRUE(pass_->set_scene(scene::make_cornell_box_scene()));
    scene_ = scene::make_cornell_box_scene();
    EXPECT_EQ(pass_->emitter_count(), 2u);
    const HostImage img = render();
    ASSERT_FALSE(img.empty());
    expect_finite_non_negative(img);
    EXPECT_NE(pixel(img, 0, 0), glm::dvec3(1.0));  // no longer the furnace's white background
}
