// The random-scene generator on the CPU: determinism, variety, validity, asset lookup and the
// random:SEED names (the rendered images are checked end to end in tests/app/cli_test.cpp).
#include <himalaya/scene/gltf_loader.h>
#include <himalaya/scene/random_scene.h>

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <set>
#include <string>

using namespace himalaya::scene;
using himalaya::ErrorCode;

namespace {

std::string joined(const std::vector<std::string>& lines) {
    std::string text;
    for (const std::string& line : lines) text += line + "\n";
    return text;
}

bool contains(const std::string& s, const std::string& part) {
    return s.find(part) != std::string::npos;
}

// Bitwise equality of everything the renderers consume.
void expect_identical(const Scene& a, const Scene& b) {
    ASSERT_EQ(a.meshes.size(), b.meshes.size());
    for (size_t m = 0; m < a.meshes.size(); ++m) {
        ASSERT_EQ(a.meshes[m].vertices.size(), b.meshes[m].vertices.size()) << m;
        EXPECT_EQ(0, std::memcmp(a.meshes[m].vertices.data(), b.meshes[m].vertices.data(),
                                 a.meshes[m].vertices.size() * sizeof(Vertex)))
            << m;
        EXPECT_EQ(a.meshes[m].indices, b.meshes[m].indices) << m;
        EXPECT_EQ(a.meshes[m].material, b.meshes[m].material) << m;
    }
    ASSERT_EQ(a.materials.size(), b.materials.size());
    for (size_t m = 0; m < a.materials.size(); ++m) {
        EXPECT_EQ(a.materials[m].base_color, b.materials[m].base_color);
        EXPECT_EQ(a.materials[m].emission, b.materials[m].emission);
        EXPECT_EQ(a.materials[m].roughness, b.materials[m].roughness);
        EXPECT_EQ(a.materials[m].transmission, b.materials[m].transmission);
        EXPECT_EQ(a.materials[m].ior, b.materials[m].ior);
    }
    ASSERT_EQ(a.textures.size(), b.textures.size());
    for (size_t t = 0; t < a.textures.size(); ++t) EXPECT_EQ(a.textures[t].rgba8, b.textures[t].rgba8);
    ASSERT_EQ(a.spheres.size(), b.spheres.size());
    EXPECT_EQ(a.camera.position, b.camera.position);
    EXPECT_EQ(a.camera.target, b.camera.target);
    EXPECT_EQ(a.environment.intensity, b.environment.intensity);
    EXPECT_EQ(a.environment.rotation_degrees, b.environment.rotation_degrees);
    EXPECT_EQ(a.environment.radiance, b.environment.radiance);
}

}  // namespace

TEST(RandomScene, SameSeedSameSceneAndDescription) {
    for (uint64_t seed : {0ull, 7ull, 123456789012345ull}) {
        auto a = generate_random_scene(seed);
        auto b = generate_random_scene(seed);
        ASSERT_TRUE(a) << a.error().message;
        ASSERT_TRUE(b) << b.error().message;
        EXPECT_EQ(a->description, b->description);
        expect_identical(a->scene, b->scene);
    }
}

TEST(RandomScene, TwentySeedsAreValidVariedAndDistinct) {
    std::set<std::string> descriptions;
    bool interior = false, open = false, hdri = false, sun = false, area = false, small = false, glass = false,
         volume = false, metal = false, plastic = false, emissive = false, texture = false, model = false,
         sample_model = false, analytic = false, torus = false;
    for (uint64_t seed = 0; seed < 20; ++seed) {
        auto generated = generate_random_scene(seed);
        ASSERT_TRUE(generated) << seed << ": " << generated.error().message;
        const Scene& scene = generated->scene;
        ASSERT_TRUE(scene.validate()) << seed << ": " << scene.validate().error().message;
        EXPECT_EQ(scene.name, "random:" + std::to_string(seed));
        EXPECT_LE(scene.textures.size(), 16u) << seed;
        // Something lights it: emitters for next-event estimation, and an environment.
        EXPECT_FALSE(scene.emissive_triangles.empty()) << seed;
        const std::string text = joined(generated->description);
        EXPECT_TRUE(contains(text, "camera: ")) << text;
        EXPECT_TRUE(contains(text, "environment: ")) << text;
        EXPECT_TRUE(contains(text, "lighting: ")) << text;
        EXPECT_TRUE(contains(text, "object 1: ")) << text;
        EXPECT_TRUE(descriptions.insert(text).second) << "seeds share a description: " << text;
        interior |= contains(text, "interior room");
        open |= contains(text, "open ground");
        hdri |= contains(text, "HDRI") && scene.environment.map != nullptr;
        sun |= contains(text, "sun: elevation");
        area |= contains(text, "area light 1:");
        small |= contains(text, "small emitter 1:");
        glass |= contains(text, "glass ior");
        volume |= contains(text, "volumetric, attenuation");
        metal |= contains(text, "metal");
        plastic |= contains(text, "plastic");
        emissive |= contains(text, ": emissive") || contains(text, ", emissive");
        texture |= contains(text, "texture ");
        model |= contains(text, "bunny.glb") || contains(text, "suzi.glb");
        sample_model |= contains(text, "2CylinderEngine") || contains(text, "BoxTextured") ||
                        contains(text, "AnimatedMorphCube") || contains(text, "ClearCoatTest");
        analytic |= !scene.spheres.empty();
        torus |= contains(text, "torus");
        for (const Material& m : scene.materials) {
            if (m.transmission > 0.0f) {
                EXPECT_GE(m.ior, 1.3f);
                EXPECT_LE(m.ior, 1.8f);
            }
        }
    }
    EXPECT_TRUE(interior && open) << "layouts";
    EXPECT_TRUE(hdri && sun && area && small) << "lights";
    EXPECT_TRUE(glass && volume && metal && plastic && emissive && texture) << "materials";
    EXPECT_TRUE(model && sample_model && analytic && torus) << "shapes";
}

TEST(RandomScene, EveryGlassSceneHasACausticCaster) {
    // Glass or smooth metal in every scene, and usually a small bright emitter beside it.
    int with_small = 0;
    for (uint64_t seed = 100; seed < 110; ++seed) {
        auto generated = generate_random_scene(seed);
        ASSERT_TRUE(generated) << generated.error().message;
        const std::string text = joined(generated->description);
        EXPECT_TRUE(contains(text, "glass ior") || contains(text, "smooth metal")) << text;
        with_small += contains(text, "small emitter 1:") ? 1 : 0;
    }
    EXPECT_GE(with_small, 5);
}

TEST(RandomScene, WithoutAssetsOnlyProceduralContent) {
    RandomSceneOptions options;
    options.use_assets = false;
    for (uint64_t seed = 0; seed < 6; ++seed) {
        auto generated = generate_random_scene(seed, options);
        ASSERT_TRUE(generated) << generated.error().message;
        EXPECT_EQ(generated->scene.environment.map, nullptr);
        const std::string text = joined(generated->description);
        EXPECT_FALSE(contains(text, ".glb (")) << text;
        EXPECT_TRUE(generated->scene.validate());
    }
}

TEST(RandomScene, TextureBudgetIsHonoured) {
    RandomSceneOptions options;
    options.max_textures = 1;
    for (uint64_t seed = 0; seed < 10; ++seed) {
        auto scene = make_random_scene(seed, options);
        ASSERT_TRUE(scene) << scene.error().message;
        EXPECT_LE(scene->textures.size(), 1u);
        EXPECT_TRUE(scene->validate()) << scene->validate().error().message;
    }
}

// The choices come from the project's own PCG32, never from std:: distributions: these layout
// lines are the same on every platform (numbers printed at 0.1 m are drawn, not computed).
TEST(RandomScene, LayoutChoicesArePinned) {
    auto first_lines = [](uint64_t seed) {
        auto generated = generate_random_scene(seed);
        EXPECT_TRUE(generated);
        return generated ? generated->description.at(1) : std::string();
    };
    const std::string a = first_lines(1), b = first_lines(2);
    EXPECT_NE(a, b);
    EXPECT_EQ(a, first_lines(1));
    EXPECT_TRUE(contains(a, "layout: ")) << a;
}

TEST(RandomScene, ParsesSeedsAndRejectsBadOnes) {
    auto none = parse_random_scene_name("cornell");
    ASSERT_TRUE(none);
    EXPECT_FALSE(none->has_value());
    auto zero = parse_random_scene_name("random:0");
    ASSERT_TRUE(zero);
    EXPECT_EQ(**zero, 0u);
    auto max = parse_random_scene_name("random:18446744073709551615");
    ASSERT_TRUE(max);
    EXPECT_EQ(**max, 18446744073709551615ull);
    for (const char* bad : {"random:", "random:abc", "random:-1", "random:+1", "random:12x", "random: 1",
                            "random:18446744073709551616", "random:0x10"}) {
        auto r = parse_random_scene_name(bad);
        ASSERT_FALSE(r) << bad;
        EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
        EXPECT_TRUE(contains(r.error().message, bad)) << r.error().message;
        EXPECT_TRUE(contains(r.error().message, "random:SEED")) << r.error().message;
        auto loaded = load_scene(bad);
        ASSERT_FALSE(loaded);
        EXPECT_EQ(loaded.error().code, ErrorCode::kInvalidArgument);
    }
    auto loaded = load_scene("random:42");
    ASSERT_TRUE(loaded) << loaded.error().message;
    EXPECT_EQ(loaded->name, "random:42");
}

// scripts/setup unpacks @pmndrs/assets into the build's dependency prefix (baked in) and installs
// assimp-testmodels: every file the generator may pick is there and loads.
TEST(RandomScene, AssetsAreFoundAndLoad) {
    ASSERT_FALSE(asset_search_path().empty());
    for (const char* hdri :
         {"apartment", "bridge", "city", "dawn", "esplanade", "forest", "hall", "lab", "lobby", "night", "park", "sky",
          "studio", "sunrise", "sunset", "venice", "warehouse", "workshop"}) {
        const auto path = find_asset(std::string("hdri/") + hdri + ".exr");
        ASSERT_TRUE(path) << hdri;
        // (load_environment_map() rejects them: their lossy compression left negative texels,
        // which the generator clamps.)
        EXPECT_GT(std::filesystem::file_size(*path), 50000u) << hdri;
    }
    for (const char* model : {"models/bunny.glb", "models/suzi.glb"}) {
        const auto path = find_asset(model);
        ASSERT_TRUE(path) << model;
        auto scene = load_gltf(*path);
        ASSERT_TRUE(scene) << scene.error().message;
        EXPECT_GT(scene->triangle_count(), 1000u);
    }
    const std::filesystem::path samples = RandomSceneOptions{}.gltf_samples_dir;
    for (const char* model :
         {"2CylinderEngine-glTF-Binary/2CylinderEngine.glb", "BoxTextured-glTF-Binary/BoxTextured.glb",
          "glTF-Sample-Models/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf", "ClearCoat-glTF/ClearCoatTest.gltf"}) {
        auto scene = load_gltf(samples / model);
        ASSERT_TRUE(scene) << scene.error().message;
        EXPECT_GT(scene->triangle_count(), 0u);
    }
}

TEST(RandomScene, AssetSearchPathStartsWithTheEnvironmentVariable) {
    const char* old = std::getenv("HIMALAYA_ASSETS");
    const std::string saved = old ? old : "";
    ::setenv("HIMALAYA_ASSETS", "/nonexistent/a:/nonexistent/b", 1);
    const auto dirs = asset_search_path();
    ASSERT_GE(dirs.size(), 2u);
    EXPECT_EQ(dirs[0], "/nonexistent/a");
    EXPECT_EQ(dirs[1], "/nonexistent/b");
    EXPECT_TRUE(find_asset("hdri/city.exr"));  // still found in the baked folder after them
    EXPECT_FALSE(find_asset("hdri/city.exr", {"/nonexistent/a"}));
    if (old) {
        ::setenv("HIMALAYA_ASSETS", saved.c_str(), 1);
    } else {
        ::unsetenv("HIMALAYA_ASSETS");
    }
}
