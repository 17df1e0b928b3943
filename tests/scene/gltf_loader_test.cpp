// glTF loading: every file is written by the test itself (JSON by nlohmann, PNG by stb), into
// the test's output folder, as .gltf with embedded or external data and as .glb.
#include <himalaya/scene/gltf_loader.h>
#include <himalaya/scene/scene.h>

#include <support/test_paths.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb/stb_image_write.h>
#pragma GCC diagnostic pop

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

using namespace himalaya::scene;
using namespace himalaya::base;  // NOLINT: test code
using himalaya::ErrorCode;
using json = nlohmann::json;
namespace fs = std::filesystem;

namespace {

constexpr int kFloat = 5126;
constexpr int kUnsignedShort = 5123;
constexpr int kUnsignedByte = 5121;

std::string base64(const std::vector<uint8_t>& data) {
    constexpr const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    size_t i = 0;
    for (; i + 2 < data.size(); i += 3) {
        const uint32_t v = uint32_t(data[i]) << 16 | uint32_t(data[i + 1]) << 8 | data[i + 2];
        for (int k = 3; k >= 0; --k) out += kAlphabet[(v >> (6 * k)) & 63];
    }
    if (i + 1 == data.size()) {
        const uint32_t v = uint32_t(data[i]) << 16;
        out += kAlphabet[(v >> 18) & 63];
        out += kAlphabet[(v >> 12) & 63];
        out += "==";
    } else if (i + 2 == data.size()) {
        const uint32_t v = uint32_t(data[i]) << 16 | uint32_t(data[i + 1]) << 8;
        out += kAlphabet[(v >> 18) & 63];
        out += kAlphabet[(v >> 12) & 63];
        out += kAlphabet[(v >> 6) & 63];
        out += '=';
    }
    return out;
}

std::vector<uint8_t> png_rgba(int w, int h, const std::vector<uint8_t>& rgba) {
    std::vector<uint8_t> out;
    stbi_write_png_to_func(
        [](void* context, void* data, int size) {
            auto* v = static_cast<std::vector<uint8_t>*>(context);
            v->insert(v->end(), static_cast<uint8_t*>(data), static_cast<uint8_t*>(data) + size);
        },
        &out, w, h, 4, rgba.data(), w * 4);
    return out;
}

void write_bytes(const fs::path& path, const std::vector<uint8_t>& bytes) {
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

void write_text(const fs::path& path, const std::string& text) {
    std::ofstream(path, std::ios::binary) << text;
}

// Builds a glTF document with one binary buffer.
struct Builder {
    json doc = {{"asset", {{"version", "2.0"}}}};
    std::vector<uint8_t> bin;

    size_t add_bytes(const void* data, size_t size) {
        while (bin.size() % 4 != 0) bin.push_back(0);
        const size_t offset = bin.size();
        bin.insert(bin.end(), static_cast<const uint8_t*>(data), static_cast<const uint8_t*>(data) + size);
        return offset;
    }
    int add_view(size_t offset, size_t length) {
        doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", length}});
        return int(doc["bufferViews"].size()) - 1;
    }
    int add_accessor(int view, int component_type, size_t count, const std::string& type) {
        doc["accessors"].push_back(
            {{"bufferView", view}, {"componentType", component_type}, {"count", count}, {"type", type}});
        return int(doc["accessors"].size()) - 1;
    }
    template <typename T>
    int add_data(const std::vector<T>& values, int component_type, const std::string& type, size_t count) {
        const size_t bytes = values.size() * sizeof(T);
        const int view = add_view(add_bytes(values.data(), bytes), bytes);
        return add_accessor(view, component_type, count, type);
    }
    int add_vec3(const std::vector<glm::vec3>& v) { return add_data(v, kFloat, "VEC3", v.size()); }
    int add_vec2(const std::vector<glm::vec2>& v) { return add_data(v, kFloat, "VEC2", v.size()); }
    int add_indices(const std::vector<uint16_t>& v) { return add_data(v, kUnsignedShort, "SCALAR", v.size()); }

    // A mesh with one primitive; returns the mesh index.
    int add_mesh(json attributes, int indices = -1, int material = -1, int mode = -1) {
        json prim = {{"attributes", std::move(attributes)}};
        if (indices >= 0) prim["indices"] = indices;
        if (material >= 0) prim["material"] = material;
        if (mode >= 0) prim["mode"] = mode;
        doc["meshes"].push_back({{"primitives", json::array({prim})}});
        return int(doc["meshes"].size()) - 1;
    }
    int add_node(json node) {
        doc["nodes"].push_back(std::move(node));
        return int(doc["nodes"].size()) - 1;
    }
    void set_scene(std::vector<int> roots) {
        doc["scenes"] = json::array({{{"nodes", roots}}});
        doc["scene"] = 0;
    }

    // .gltf with the buffer embedded as a data URI (or external when `bin_name` is given).
    fs::path write_gltf(const fs::path& path, const std::string& bin_name = "") {
        json d = doc;
        if (!bin.empty()) {
            json buffer = {{"byteLength", bin.size()}};
            if (bin_name.empty()) {
                buffer["uri"] = "data:application/octet-stream;base64," + base64(bin);
            } else {
                buffer["uri"] = bin_name;
                write_bytes(path.parent_path() / bin_name, bin);
            }
            d["buffers"] = json::array({buffer});
        }
        write_text(path, d.dump(1));
        return path;
    }

    std::vector<uint8_t> glb_bytes() const {
        json d = doc;
        if (!bin.empty()) d["buffers"] = json::array({{{"byteLength", bin.size()}}});
        std::string text = d.dump();
        while (text.size() % 4 != 0) text += ' ';
        std::vector<uint8_t> body = bin;
        while (body.size() % 4 != 0) body.push_back(0);
        std::vector<uint8_t> out;
        auto u32 = [&](uint32_t v) {
            for (int i = 0; i < 4; ++i) out.push_back(uint8_t(v >> (8 * i)));
        };
        const uint32_t total = 12 + 8 + uint32_t(text.size()) + (body.empty() ? 0 : 8 + uint32_t(body.size()));
        u32(0x46546C67);  // "glTF"
        u32(2);
        u32(total);
        u32(uint32_t(text.size()));
        u32(0x4E4F534A);  // "JSON"
        out.insert(out.end(), text.begin(), text.end());
        if (!body.empty()) {
            u32(uint32_t(body.size()));
            u32(0x004E4942);  // "BIN\0"
            out.insert(out.end(), body.begin(), body.end());
        }
        return out;
    }
    fs::path write_glb(const fs::path& path) const {
        write_bytes(path, glb_bytes());
        return path;
    }
};

const std::vector<glm::vec3> kQuadPositions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
const std::vector<glm::vec2> kQuadUvs = {{0, 1}, {1, 1}, {1, 0}, {0, 0}};
const std::vector<uint16_t> kQuadIndices = {0, 1, 2, 0, 2, 3};

// A unit quad in the z = 0 plane facing +z, indexed, with normals and uvs.
json quad_attributes(Builder& b) {
    return {{"POSITION", b.add_vec3(kQuadPositions)},
            {"NORMAL", b.add_vec3(std::vector<glm::vec3>(4, glm::vec3(0, 0, 1)))},
            {"TEXCOORD_0", b.add_vec2(kQuadUvs)}};
}

bool contains(const std::string& s, const std::string& part) {
    return s.find(part) != std::string::npos;
}

// The load fails, naming the file and each of `parts`.
void expect_error(const fs::path& path, std::initializer_list<std::string> parts) {
    auto scene = load_gltf(path);
    ASSERT_FALSE(scene) << path << " loaded, but should not have";
    const std::string& message = scene.error().message;
    EXPECT_TRUE(contains(message, path.string())) << message;
    for (const std::string& part : parts)
        EXPECT_TRUE(contains(message, part)) << "'" << part << "' not in: " << message;
}

glm::vec3 geometric_normal(const Scene& scene, const TriangleRef& ref) {
    const Triangle t = scene.triangle(ref);
    return glm::normalize(glm::cross(t.v1 - t.v0, t.v2 - t.v0));
}

}  // namespace

TEST(Gltf, EmbeddedQuadWithMaterialCameraAndTransform) {
    Builder b;
    const int mesh = b.add_mesh(quad_attributes(b), b.add_indices(kQuadIndices), 0);
    b.doc["materials"] = json::array(
        {{{"name", "paint"},
          {"pbrMetallicRoughness",
           {{"baseColorFactor", {0.2, 0.4, 0.6, 1.0}}, {"metallicFactor", 0.25}, {"roughnessFactor", 0.75}}},
          {"emissiveFactor", {1.0, 0.5, 0.25}},
          {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", 4.0}}}}}}});
    b.doc["cameras"] =
        json::array({{{"type", "perspective"}, {"perspective", {{"yfov", 0.8}, {"znear", 0.1}, {"zfar", 100.0}}}}});
    const int quad = b.add_node({{"mesh", mesh}, {"translation", {1.0, 2.0, 3.0}}});
    const int cam = b.add_node({{"camera", 0}, {"translation", {1.5, 2.5, 8.0}}});
    b.set_scene({quad, cam});
    const auto dir = himalaya::test::output_dir();
    auto scene = load_gltf(b.write_gltf(dir / "quad.gltf"));
    ASSERT_TRUE(scene) << scene.error().message;

    EXPECT_EQ(scene->name, "quad");
    ASSERT_EQ(scene->meshes.size(), 1u);
    const Mesh& m = scene->meshes[0];
    ASSERT_EQ(m.vertices.size(), 4u);
    ASSERT_EQ(m.indices.size(), 6u);
    for (size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(m.vertices[i].position, kQuadPositions[i] + glm::vec3(1, 2, 3));
        EXPECT_EQ(m.vertices[i].normal, glm::vec3(0, 0, 1));
        EXPECT_EQ(m.vertices[i].uv, kQuadUvs[i]);
    }
    EXPECT_FALSE(m.has_tangents);
    EXPECT_GT(geometric_normal(*scene, {0, 0}).z, 0.999f);

    const Material& mat = scene->materials[m.material];
    EXPECT_EQ(mat.name, "paint");
    EXPECT_FLOAT_EQ(mat.base_color.r, 0.2f);
    EXPECT_FLOAT_EQ(mat.base_color.g, 0.4f);
    EXPECT_FLOAT_EQ(mat.base_color.b, 0.6f);
    EXPECT_FLOAT_EQ(mat.metallic, 0.25f);
    EXPECT_FLOAT_EQ(mat.roughness, 0.75f);
    EXPECT_EQ(mat.emission, glm::vec3(4.0f, 2.0f, 1.0f));
    EXPECT_EQ(mat.base_color_texture, -1);
    ASSERT_EQ(scene->emissive_triangles.size(), 2u);
    EXPECT_NEAR(scene->emissive_triangles[0].area + scene->emissive_triangles[1].area, 1.0f, 1e-6f);

    EXPECT_EQ(scene->camera.position, glm::vec3(1.5f, 2.5f, 8.0f));
    EXPECT_NEAR(glm::distance(scene->camera.forward(), glm::vec3(0, 0, -1)), 0.0f, 1e-6f);
    EXPECT_NEAR(scene->camera.vertical_fov_degrees, 0.8f * 180.0f / 3.14159265f, 1e-4f);
    EXPECT_FLOAT_EQ(scene->camera.near_plane, 0.1f);
    EXPECT_FLOAT_EQ(scene->camera.far_plane, 100.0f);
    // No light in the file: the default one; glTF has no environment: uniform 1.
    EXPECT_GT(scene->light.intensity, 0.0f);
    EXPECT_GT(scene->light.direction.y, 0.0f);
    EXPECT_EQ(scene->environment.radiance, glm::vec3(1.0f));
    EXPECT_NEAR(scene->bounds.min.x, 1.0f, 1e-6f);
    EXPECT_NEAR(scene->bounds.max.y, 3.0f, 1e-6f);
}

TEST(Gltf, GlbHierarchyNonIndexedFlatNormalsAndFramingCamera) {
    Builder b;
    // Two triangles, non-indexed, no normals: the loader makes flat ones.
    const std::vector<glm::vec3> tris = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 0}, {0, 1, 0}, {0, 0, -1}};
    const int mesh = b.add_mesh({{"POSITION", b.add_vec3(tris)}});
    // Parent: scale 2 then move by (10, 0, 0) (matrix, column-major); child: rotate 90° about +y.
    const int child = b.add_node({{"mesh", mesh}, {"rotation", {0.0, std::sqrt(0.5), 0.0, std::sqrt(0.5)}}});
    const int parent =
        b.add_node({{"children", {child}}, {"matrix", {2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 2, 0, 10, 0, 0, 1}}});
    b.set_scene({parent});
    const auto dir = himalaya::test::output_dir();
    auto scene = load_gltf(b.write_glb(dir / "tree.glb"));
    ASSERT_TRUE(scene) << scene.error().message;

    ASSERT_EQ(scene->meshes.size(), 1u);
    const Mesh& m = scene->meshes[0];
    ASSERT_EQ(m.vertices.size(), 6u);
    // Rotating (1, 0, 0) by 90° about +y gives (0, 0, -1); then ×2 and +10 in x.
    EXPECT_NEAR(glm::distance(m.vertices[0].position, glm::vec3(10, 0, 0)), 0.0f, 1e-5f);
    EXPECT_NEAR(glm::distance(m.vertices[1].position, glm::vec3(10, 0, -2)), 0.0f, 1e-5f);
    EXPECT_NEAR(glm::distance(m.vertices[2].position, glm::vec3(10, 2, 0)), 0.0f, 1e-5f);
    EXPECT_NEAR(glm::distance(m.vertices[5].position, glm::vec3(8, 0, 0)), 0.0f, 1e-5f);
    // Flat normals: +z rotated to +x for the first triangle, and the winding agrees.
    for (int v = 0; v < 3; ++v) EXPECT_NEAR(glm::distance(m.vertices[v].normal, glm::vec3(1, 0, 0)), 0.0f, 1e-5f);
    for (uint32_t t = 0; t < 2; ++t) {
        EXPECT_GT(glm::dot(geometric_normal(*scene, {0, t}), m.vertices[m.indices[size_t(t) * 3]].normal), 0.999f);
    }
    // The default material of glTF (metallic 1, roughness 1, white).
    EXPECT_EQ(scene->materials[m.material].base_color, glm::vec3(1.0f));
    EXPECT_EQ(scene->materials[m.material].metallic, 1.0f);

    // Framing camera: looks at the box center and sees every corner.
    const Camera& c = scene->camera;
    EXPECT_NEAR(glm::distance(c.target, scene->bounds.center()), 0.0f, 1e-4f);
    const glm::mat4 vp = c.projection_matrix(1.0f) * c.view_matrix();
    for (int i = 0; i < 8; ++i) {
        const glm::vec3 corner((i & 1) ? scene->bounds.max.x : scene->bounds.min.x,
                               (i & 2) ? scene->bounds.max.y : scene->bounds.min.y,
                               (i & 4) ? scene->bounds.max.z : scene->bounds.min.z);
        const glm::vec4 clip = vp * glm::vec4(corner, 1.0f);
        EXPECT_LT(std::fabs(clip.x / clip.w), 1.0f);
        EXPECT_LT(std::fabs(clip.y / clip.w), 1.0f);
        EXPECT_GT(clip.z / clip.w, 0.0f);
        EXPECT_LT(clip.z / clip.w, 1.0f);
    }
}

TEST(Gltf, TexturedQuadDecodesImagesPerUse) {
    Builder b;
    const std::vector<uint8_t> texels = {255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 10, 20, 30, 40};
    const std::vector<uint8_t> png = png_rgba(2, 2, texels);
    ASSERT_FALSE(png.empty());
    const int mesh = b.add_mesh(quad_attributes(b), b.add_indices(kQuadIndices), 0);
    b.doc["images"] = json::array({{{"uri", "data:image/png;base64," + base64(png)}}});
    b.doc["samplers"] = json::array({{{"magFilter", 9728}, {"wrapS", 33071}, {"wrapT", 33648}}});
    b.doc["textures"] = json::array({{{"source", 0}, {"sampler", 0}}});
    b.doc["materials"] =
        json::array({{{"pbrMetallicRoughness",
                       {{"baseColorTexture", {{"index", 0}}}, {"metallicRoughnessTexture", {{"index", 0}}}}},
                      {"normalTexture", {{"index", 0}, {"scale", 0.5}}},
                      {"emissiveTexture", {{"index", 0}}},
                      {"emissiveFactor", {1.0, 1.0, 1.0}}}});
    b.set_scene({b.add_node({{"mesh", mesh}})});
    const auto dir = himalaya::test::output_dir();
    auto scene = load_gltf(b.write_gltf(dir / "textured.gltf"));
    ASSERT_TRUE(scene) << scene.error().message;

    // One image, used as colour (sRGB) and as data (linear): two textures.
    ASSERT_EQ(scene->textures.size(), 2u);
    const Material& mat = scene->materials[0];
    const Texture& color = scene->textures[size_t(mat.base_color_texture)];
    const Texture& data = scene->textures[size_t(mat.normal_texture)];
    EXPECT_TRUE(color.srgb);
    EXPECT_FALSE(data.srgb);
    EXPECT_EQ(mat.emissive_texture, mat.base_color_texture);
    EXPECT_EQ(mat.metallic_roughness_texture, mat.normal_texture);
    EXPECT_FLOAT_EQ(mat.normal_scale, 0.5f);
    for (const Texture* t : {&color, &data}) {
        EXPECT_EQ(t->width, 2u);
        EXPECT_EQ(t->height, 2u);
        EXPECT_EQ(t->rgba8, texels);
        EXPECT_TRUE(t->nearest);
        EXPECT_EQ(t->wrap_u, TextureWrap::kClampToEdge);
        EXPECT_EQ(t->wrap_v, TextureWrap::kMirroredRepeat);
    }
    // A normal-mapped material gets tangents: along +u (= +x here), orthogonal to the normal.
    const Mesh& m = scene->meshes[0];
    EXPECT_TRUE(m.has_tangents);
    for (const Vertex& v : m.vertices) {
        EXPECT_NEAR(glm::distance(glm::vec3(v.tangent), glm::vec3(1, 0, 0)), 0.0f, 1e-5f);
        EXPECT_EQ(std::fabs(v.tangent.w), 1.0f);
    }
    // The emitter's radiance is the factor times the texture's mean (sRGB decoded).
    ASSERT_EQ(scene->emissive_triangles.size(), 2u);
    EXPECT_GT(scene->emissive_triangles[0].radiance.r, 0.2f);
    EXPECT_LT(scene->emissive_triangles[0].radiance.r, 0.3f);
}

TEST(Gltf, ExternalBufferAndImageFiles) {
    Builder b;
    const int mesh = b.add_mesh(quad_attributes(b), b.add_indices(kQuadIndices), 0);
    b.doc["images"] = json::array({{{"uri", "my%20texture.png"}}});
    b.doc["textures"] = json::array({{{"source", 0}}});
    b.doc["materials"] = json::array({{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}});
    b.set_scene({b.add_node({{"mesh", mesh}})});
    const auto dir = himalaya::test::output_dir();
    write_bytes(dir / "my texture.png", png_rgba(1, 1, {1, 2, 3, 4}));
    const fs::path path = b.write_gltf(dir / "external.gltf", "external.bin");
    auto scene = load_gltf(path);
    ASSERT_TRUE(scene) << scene.error().message;
    ASSERT_EQ(scene->textures.size(), 1u);
    EXPECT_EQ(scene->textures[0].rgba8, (std::vector<uint8_t>{1, 2, 3, 4}));
    EXPECT_EQ(scene->meshes[0].vertices.size(), 4u);

    // Without the image file: an error naming the file, the image and the missing path.
    fs::remove(dir / "my texture.png");
    expect_error(path, {"image 0", "my texture.png"});
    // Without the buffer file.
    fs::remove(dir / "external.bin");
    auto missing = load_gltf(path);
    ASSERT_FALSE(missing);
    EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
    expect_error(path, {"external.bin"});
}

TEST(Gltf, MirroringTransformKeepsNormalsAndWindingTogether) {
    Builder b;
    const int mesh = b.add_mesh(quad_attributes(b), b.add_indices(kQuadIndices));
    b.set_scene({b.add_node({{"mesh", mesh}, {"scale", {1.0, 1.0, -1.0}}})});
    const auto dir = himalaya::test::output_dir();
    auto scene = load_gltf(b.write_gltf(dir / "mirror.gltf"));
    ASSERT_TRUE(scene) << scene.error().message;
    const Mesh& m = scene->meshes[0];
    for (const Vertex& v : m.vertices) EXPECT_NEAR(glm::distance(v.normal, glm::vec3(0, 0, -1)), 0.0f, 1e-6f);
    for (uint32_t t = 0; t < 2; ++t) EXPECT_LT(geometric_normal(*scene, {0, t}).z, -0.999f);
}

TEST(Gltf, DirectionalLightStripAndFanPrimitives) {
    Builder b;
    const int positions = b.add_vec3(kQuadPositions);
    const int strip_indices = b.add_indices({0, 1, 3, 2});
    const int strip = b.add_mesh({{"POSITION", positions}}, strip_indices, -1, 5);
    const int fan = b.add_mesh({{"POSITION", positions}}, -1, -1, 6);
    b.doc["extensionsUsed"] = {"KHR_lights_punctual"};
    b.doc["extensions"] = {
        {"KHR_lights_punctual",
         {{"lights", json::array({{{"type", "directional"}, {"color", {1.0, 0.5, 0.25}}, {"intensity", 7.0}}})}}}};
    // Rotated -90° about x: the light's -z axis points down, so towards the light is +y.
    const int light = b.add_node({{"rotation", {-std::sqrt(0.5), 0.0, 0.0, std::sqrt(0.5)}},
                                  {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}});
    b.set_scene({b.add_node({{"mesh", strip}}), b.add_node({{"mesh", fan}}), light});
    const auto dir = himalaya::test::output_dir();
    auto scene = load_gltf(b.write_gltf(dir / "strip.gltf"));
    ASSERT_TRUE(scene) << scene.error().message;
    EXPECT_EQ(scene->triangle_count(), 4u);  // 2 from the strip, 2 from the fan
    for (const TriangleRef& ref : scene->traced_triangles()) {
        EXPECT_GT(geometric_normal(*scene, ref).z, 0.999f);  // strips alternate winding correctly
    }
    EXPECT_NEAR(glm::distance(scene->light.direction, glm::vec3(0, 1, 0)), 0.0f, 1e-5f);
    EXPECT_EQ(scene->light.color, glm::vec3(1.0f, 0.5f, 0.25f));
    EXPECT_EQ(scene->light.intensity, 7.0f);
}

TEST(Gltf, BrokenIndicesAndAccessors) {
    const auto dir = himalaya::test::output_dir();
    {  // index out of range
        Builder b;
        const int mesh = b.add_mesh(quad_attributes(b), b.add_indices({0, 1, 9, 0, 2, 3}));
        b.set_scene({b.add_node({{"mesh", mesh}})});
        expect_error(b.write_gltf(dir / "bad_index.gltf"), {"index 9", "out of range", "mesh 0 primitive 0"});
    }
    {  // accessor reaching past its buffer view
        Builder b;
        json attributes = quad_attributes(b);
        b.doc["accessors"][0]["count"] = 100;
        const int mesh = b.add_mesh(attributes, b.add_indices(kQuadIndices));
        b.set_scene({b.add_node({{"mesh", mesh}})});
        expect_error(b.write_gltf(dir / "bad_accessor.gltf"), {"POSITION", "accessor 0", "buffer view 0"});
    }
    {  // buffer view reaching past its buffer
        Builder b;
        json attributes = quad_attributes(b);
        b.doc["bufferViews"][1]["byteOffset"] = 4096;
        const int mesh = b.add_mesh(attributes, b.add_indices(kQuadIndices));
        b.set_scene({b.add_node({{"mesh", mesh}})});
        expect_error(b.write_glb(dir / "bad_view.glb"), {"buffer view 1", "buffer 0"});
    }
    {  // accessor index that does not exist
        Builder b;
        const int mesh = b.add_mesh({{"POSITION", 42}});
        b.set_scene({b.add_node({{"mesh", mesh}})});
        expect_error(b.write_gltf(dir / "no_accessor.gltf"), {"42"});
    }
    {  // indices not a multiple of 3
        Builder b;
        const int mesh = b.add_mesh(quad_attributes(b), b.add_indices({0, 1, 2, 3}));
        b.set_scene({b.add_node({{"mesh", mesh}})});
        expect_error(b.write_gltf(dir / "bad_count.gltf"), {"multiple of 3"});
    }
    {  // attribute counts disagree
        Builder b;
        json attributes = {{"POSITION", b.add_vec3(kQuadPositions)}, {"TEXCOORD_0", b.add_vec2({{0, 0}})}};
        const int mesh = b.add_mesh(attributes, b.add_indices(kQuadIndices));
        b.set_scene({b.add_node({{"mesh", mesh}})});
        expect_error(b.write_gltf(dir / "bad_uvs.gltf"), {"TEXCOORD_0", "4 positions"});
    }
    {  // sparse accessors
        Builder b;
        json attributes = quad_attributes(b);
        b.doc["accessors"][0]["sparse"] = {{"count", 1},
                                           {"indices", {{"bufferView", 0}, {"componentType", kUnsignedByte}}},
                                           {"values", {{"bufferView", 0}}}};
        const int mesh = b.add_mesh(attributes, b.add_indices(kQuadIndices));
        b.set_scene({b.add_node({{"mesh", mesh}})});
        expect_error(b.write_gltf(dir / "sparse.gltf"), {"sparse"});
    }
}

TEST(Gltf, BrokenValuesModesAndReferences) {
    const auto dir = himalaya::test::output_dir();
    {  // infinite and NaN positions
        for (float bad : {std::numeric_limits<float>::infinity(), std::numeric_limits<float>::quiet_NaN()}) {
            Builder b;
            std::vector<glm::vec3> positions = kQuadPositions;
            positions[2].y = bad;
            const int mesh = b.add_mesh({{"POSITION", b.add_vec3(positions)}}, b.add_indices(kQuadIndices));
            b.set_scene({b.add_node({{"mesh", mesh}})});
            expect_error(b.write_glb(dir / "not_finite.glb"), {"POSITION", "element 2", "not finite"});
        }
    }
    {  // points and lines
        for (int mode : {0, 1, 3}) {
            Builder b;
            const int mesh = b.add_mesh({{"POSITION", b.add_vec3(kQuadPositions)}}, -1, -1, mode);
            b.set_scene({b.add_node({{"mesh", mesh}})});
            expect_error(b.write_gltf(dir / "points.gltf"), {"primitive mode", "only triangles"});
        }
    }
    {  // material out of range
        Builder b;
        const int mesh = b.add_mesh(quad_attributes(b), b.add_indices(kQuadIndices), 5);
        b.set_scene({b.add_node({{"mesh", mesh}})});
        expect_error(b.write_gltf(dir / "bad_material.gltf"), {"material 5"});
    }
    {  // texture out of range
        Builder b;
        const int mesh = b.add_mesh(quad_attributes(b), b.add_indices(kQuadIndices), 0);
        b.doc["materials"] = json::array({{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 3}}}}}}});
        b.set_scene({b.add_node({{"mesh", mesh}})});
        expect_error(b.write_gltf(dir / "bad_texture.gltf"), {"texture 3", "material 0"});
    }
    {  // undecodable image
        Builder b;
        const int mesh = b.add_mesh(quad_attributes(b), b.add_indices(kQuadIndices), 0);
        b.doc["images"] = json::array({{{"uri", "data:image/png;base64," + base64({1, 2, 3, 4, 5, 6, 7, 8})}}});
        b.doc["textures"] = json::array({{{"source", 0}}});
        b.doc["materials"] = json::array({{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}});
        b.set_scene({b.add_node({{"mesh", mesh}})});
        expect_error(b.write_gltf(dir / "bad_image.gltf"), {"image 0", "cannot be decoded"});
    }
    {  // image in a buffer view that lies outside the buffer
        Builder b;
        const int mesh = b.add_mesh(quad_attributes(b), b.add_indices(kQuadIndices), 0);
        b.doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 1 << 20}});
        b.doc["images"] =
            json::array({{{"bufferView", int(b.doc["bufferViews"].size()) - 1}, {"mimeType", "image/png"}}});
        b.doc["textures"] = json::array({{{"source", 0}}});
        b.doc["materials"] = json::array({{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}});
        b.set_scene({b.add_node({{"mesh", mesh}})});
        expect_error(b.write_glb(dir / "bad_image_view.glb"), {"image 0", "outside"});
    }
    {  // node cycle
        Builder b;
        const int mesh = b.add_mesh(quad_attributes(b), b.add_indices(kQuadIndices));
        b.add_node({{"mesh", mesh}, {"children", {1}}});
        b.add_node({{"children", {0}}});
        b.set_scene({0});
        expect_error(b.write_gltf(dir / "cycle.gltf"), {"node 0", "cycle"});
    }
    {  // unsupported required extension
        Builder b;
        const int mesh = b.add_mesh(quad_attributes(b), b.add_indices(kQuadIndices));
        b.set_scene({b.add_node({{"mesh", mesh}})});
        b.doc["extensionsUsed"] = {"KHR_draco_mesh_compression"};
        b.doc["extensionsRequired"] = {"KHR_draco_mesh_compression"};
        expect_error(b.write_gltf(dir / "draco.gltf"), {"KHR_draco_mesh_compression"});
    }
    {  // a file without triangles
        Builder b;
        b.set_scene({b.add_node({{"name", "empty"}})});
        expect_error(b.write_gltf(dir / "empty.gltf"), {"no triangle meshes"});
    }
    {  // glTF 1.0
        Builder b;
        const int mesh = b.add_mesh(quad_attributes(b), b.add_indices(kQuadIndices));
        b.set_scene({b.add_node({{"mesh", mesh}})});
        b.doc["asset"]["version"] = "1.0";
        expect_error(b.write_gltf(dir / "old.gltf"), {"version"});
    }
}

TEST(Gltf, NotGltfTruncatedAndMissingFiles) {
    const auto dir = himalaya::test::output_dir();
    write_text(dir / "text.gltf", "this is not json at all");
    expect_error(dir / "text.gltf", {"not a valid glTF"});
    write_text(dir / "other.gltf", R"({"hello": "world"})");
    expect_error(dir / "other.gltf", {"not a valid glTF"});
    write_bytes(dir / "image.glb", png_rgba(1, 1, {0, 0, 0, 0}));
    expect_error(dir / "image.glb", {"not a valid glTF"});
    write_bytes(dir / "empty.glb", {});
    expect_error(dir / "empty.glb", {"not a valid glTF"});

    Builder b;
    const int mesh = b.add_mesh(quad_attributes(b), b.add_indices(kQuadIndices));
    b.set_scene({b.add_node({{"mesh", mesh}})});
    std::vector<uint8_t> glb = b.glb_bytes();
    for (size_t keep : {size_t(8), size_t(20), glb.size() / 2, glb.size() - 4}) {
        write_bytes(dir / "truncated.glb", std::vector<uint8_t>(glb.begin(), glb.begin() + long(keep)));
        expect_error(dir / "truncated.glb", {});
    }

    auto missing = load_gltf(dir / "nothing.gltf");
    ASSERT_FALSE(missing);
    EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
    EXPECT_TRUE(contains(missing.error().message, "nothing.gltf"));
    // Through load_scene too.
    auto via_scene = load_scene((dir / "nothing.glb").string());
    ASSERT_FALSE(via_scene);
    EXPECT_TRUE(contains(via_scene.error().message, "nothing.glb"));
}

TEST(Gltf, LoadSceneReadsGlbByExtension) {
    Builder b;
    const int mesh = b.add_mesh(quad_attributes(b), b.add_indices(kQuadIndices));
    b.set_scene({b.add_node({{"mesh", mesh}})});
    const auto dir = himalaya::test::output_dir();
    auto scene = load_scene(b.write_glb(dir / "Quad.GLB").string());
    ASSERT_TRUE(scene) << scene.error().message;
    EXPECT_EQ(scene->triangle_count(), 2u);
    EXPECT_TRUE(scene->validate());
}

TEST(Gltf, CorruptedFilesFailCleanly) {
    // A valid textured, hierarchical file, then random damage: numbers in the JSON replaced by
    // hostile values, and random bytes of the .glb overwritten. Every load must return (a scene
    // or an error naming the file); under ASan this also proves nothing is read out of bounds.
    Builder b;
    const std::vector<uint8_t> png = png_rgba(2, 2, std::vector<uint8_t>(16, 128));
    const int view = b.add_view(b.add_bytes(png.data(), png.size()), png.size());
    const int mesh = b.add_mesh(quad_attributes(b), b.add_indices(kQuadIndices), 0);
    b.doc["images"] = json::array({{{"bufferView", view}, {"mimeType", "image/png"}}});
    b.doc["textures"] = json::array({{{"source", 0}}});
    b.doc["materials"] = json::array(
        {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}, {"normalTexture", {{"index", 0}}}}});
    b.doc["cameras"] = json::array({{{"type", "perspective"}, {"perspective", {{"yfov", 0.7}, {"znear", 0.1}}}}});
    const int child = b.add_node({{"mesh", mesh}, {"scale", {1.0, 2.0, 1.0}}});
    b.set_scene({b.add_node({{"children", {child}}, {"translation", {0.0, 0.0, 1.0}}}),
                 b.add_node({{"camera", 0}, {"translation", {0.0, 0.0, 5.0}}})});
    const auto dir = himalaya::test::output_dir();
    ASSERT_TRUE(load_gltf(b.write_glb(dir / "valid.glb")));

    std::vector<json::json_pointer> numbers;
    std::function<void(const json&, const json::json_pointer&)> collect = [&](const json& j,
                                                                              const json::json_pointer& at) {
        if (j.is_number()) numbers.push_back(at);
        if (j.is_object()) {
            for (auto it = j.begin(); it != j.end(); ++it) collect(*it, at / it.key());
        }
        if (j.is_array()) {
            for (size_t i = 0; i < j.size(); ++i) collect(j[i], at / i);
        }
    };
    collect(b.doc, json::json_pointer());
    const std::vector<json> hostile = {0, 1, 3, 5, 7, 100, 4096, 65535, 4294967295.0, -1, -7, 1e30, 0.5};
    std::mt19937 rng(1234);
    int failures = 0;
    for (int i = 0; i < 150; ++i) {
        Builder damaged = b;
        for (int k = 0; k < 1 + i % 3; ++k) {
            damaged.doc[numbers[rng() % numbers.size()]] = hostile[rng() % hostile.size()];
        }
        const fs::path path = damaged.write_glb(dir / "damaged.glb");
        auto scene = load_gltf(path);
        if (!scene) {
            ++failures;
            EXPECT_TRUE(contains(scene.error().message, path.string())) << scene.error().message;
        }
    }
    EXPECT_GT(failures, 30);

    const std::vector<uint8_t> glb = b.glb_bytes();
    for (int i = 0; i < 150; ++i) {
        std::vector<uint8_t> bytes = glb;
        for (int k = 0; k < 1 + i % 8; ++k) bytes[rng() % bytes.size()] = uint8_t(rng());
        write_bytes(dir / "bytes.glb", bytes);
        auto scene = load_gltf(dir / "bytes.glb");
        if (!scene) {
            EXPECT_TRUE(contains(scene.error().message, "bytes.glb")) << scene.error().message;
        }
    }
}

TEST(Gltf, MaterialExtensionsTransmissionIorVolumeSpecularTransformAndStrength) {
    Builder b;
    const std::vector<uint8_t> texels = {255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 255, 255, 255, 255};
    const std::vector<uint8_t> png = png_rgba(2, 2, texels);
    const int mesh = b.add_mesh(quad_attributes(b), b.add_indices(kQuadIndices), 0);
    b.doc["extensionsUsed"] = {"KHR_materials_transmission", "KHR_materials_ior",
                               "KHR_materials_volume",       "KHR_materials_specular",
                               "KHR_texture_transform",      "KHR_materials_emissive_strength"};
    b.doc["extensionsRequired"] = {"KHR_materials_transmission", "KHR_texture_transform"};
    b.doc["images"] = json::array({{{"uri", "data:image/png;base64," + base64(png)}}});
    b.doc["samplers"] = json::array({{{"magFilter", 9728}, {"wrapS", 33071}, {"wrapT", 10497}}});
    b.doc["textures"] = json::array({{{"source", 0}, {"sampler", 0}}});
    const json transform = {
        {"KHR_texture_transform", {{"offset", {0.5, 0.25}}, {"scale", {2.0, 3.0}}, {"rotation", 0.5}}}};
    b.doc["materials"] = json::array(
        {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}, {"extensions", transform}}}}},
          {"emissiveTexture", {{"index", 0}}},
          {"emissiveFactor", {1.0, 0.5, 0.25}},
          {"extensions",
           {{"KHR_materials_transmission",
             {{"transmissionFactor", 0.75}, {"transmissionTexture", {{"index", 0}, {"extensions", transform}}}}},
            {"KHR_materials_ior", {{"ior", 1.33}}},
            {"KHR_materials_volume",
             {{"thicknessFactor", 0.1}, {"attenuationDistance", 2.0}, {"attenuationColor", {0.5, 0.6, 0.7}}}},
            {"KHR_materials_specular", {{"specularFactor", 0.0}}},
            {"KHR_materials_emissive_strength", {{"emissiveStrength", 4.0}}}}}}});
    b.set_scene({b.add_node({{"mesh", mesh}})});
    const auto dir = himalaya::test::output_dir();
    auto scene = load_gltf(b.write_gltf(dir / "extensions.gltf"));
    ASSERT_TRUE(scene) << scene.error().message;
    const Material& m = scene->materials[0];
    EXPECT_FLOAT_EQ(m.transmission, 0.75f);
    EXPECT_FLOAT_EQ(m.ior, 1.33f);
    EXPECT_FALSE(m.thin_walled);
    EXPECT_FLOAT_EQ(m.attenuation_distance, 2.0f);
    EXPECT_EQ(m.attenuation_color, glm::vec3(0.5f, 0.6f, 0.7f));
    EXPECT_FLOAT_EQ(m.specular, 0.0f);
    EXPECT_EQ(m.emission, glm::vec3(4.0f, 2.0f, 1.0f));
    ASSERT_GE(m.transmission_texture, 0);
    EXPECT_FALSE(scene->textures[size_t(m.transmission_texture)].srgb);
    const TextureTransform& t = m.texture_transforms[size_t(TextureSlot::kBaseColor)];
    EXPECT_EQ(t.offset, glm::vec2(0.5f, 0.25f));
    EXPECT_EQ(t.scale, glm::vec2(2.0f, 3.0f));
    EXPECT_FLOAT_EQ(t.rotation, 0.5f);
    EXPECT_FALSE(m.texture_transforms[size_t(TextureSlot::kTransmission)].is_identity());
    EXPECT_TRUE(m.texture_transforms[size_t(TextureSlot::kEmissive)].is_identity());
    // The extension's own example: rotation 90° with offset (0, 1) and scale 0.5 reads the lower
    // left quadrant: uv (1, 0) -> (0, 0.5), uv (0, 1) -> (0.5, 1).
    const TextureTransform example{{0.0f, 1.0f}, {0.5f, 0.5f}, 1.57079632679f};
    EXPECT_NEAR(glm::distance(example.apply({1.0f, 0.0f}), glm::vec2(0.0f, 0.5f)), 0.0f, 1e-6f);
    EXPECT_NEAR(glm::distance(example.apply({0.0f, 1.0f}), glm::vec2(0.5f, 1.0f)), 0.0f, 1e-6f);
    const Texture& tex = scene->textures[size_t(m.base_color_texture)];
    EXPECT_TRUE(tex.nearest);
    EXPECT_EQ(tex.wrap_u, TextureWrap::kClampToEdge);
    EXPECT_EQ(tex.wrap_v, TextureWrap::kRepeat);

    // Without KHR_materials_volume the surface is thin-walled; a bad ior fails with the material.
    b.doc["materials"][0]["extensions"].erase("KHR_materials_volume");
    auto thin = load_gltf(b.write_gltf(dir / "thin.gltf"));
    ASSERT_TRUE(thin) << thin.error().message;
    EXPECT_TRUE(thin->materials[0].thin_walled);
    b.doc["materials"][0]["extensions"]["KHR_materials_ior"]["ior"] = 0.5;
    expect_error(b.write_gltf(dir / "bad_ior.gltf"), {"material 0", "index of refraction"});
    b.doc["materials"][0]["extensions"]["KHR_materials_ior"]["ior"] = 1.5;
    b.doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"]["KHR_texture_transform"]["scale"] =
        "big";
    expect_error(b.write_gltf(dir / "bad_transform.gltf"), {"KHR_texture_transform", "scale"});
}
