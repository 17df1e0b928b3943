// End-to-end tests of `himalaya dataset` (the real binary on lavapipe): the files and names the
// trainer reads (oidn-compat.md §6.1), resuming, determinism, the validation split's hard cases and
// bad input.
#include <himalaya/base/host_image.h>
#include <himalaya/io/image_io.h>

#include "support/test_paths.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <iterator>
#include <set>

namespace fs = std::filesystem;
using himalaya::test::himalaya_binary;
using himalaya::test::output_dir;
using himalaya::test::run_command;

namespace {

int run_dataset(const fs::path& dir, const std::string& extra, std::string* output) {
    return run_command(himalaya_binary().string() + " --validation dataset -o " + dir.string() +
                           " --size 24 --spp 1,2,4 --ref-spp 16 --ref-min-psnr 0 " + extra,
                       output);
}

std::set<std::string> files_in(const fs::path& dir) {
    std::set<std::string> names;
    for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
    return names;
}

std::string bytes_of(const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

nlohmann::json json_of(const fs::path& p) {
    std::ifstream f(p);
    return nlohmann::json::parse(f);
}

}  // namespace

TEST(Dataset, WritesExactlyTheTrainersFilesAndResumes) {
    const fs::path dir = output_dir();
    std::string out;
    ASSERT_EQ(run_dataset(dir, "--scenes 2 --valid 1 --seed 5", &out), 0) << out;
    EXPECT_EQ(out.find("validation messages"), std::string::npos) << out;

    // Exactly: per scene 3 sample counts x (hdr, alb, nrm), the reference's hdr/alb/nrm, the JSON.
    for (const auto& [split, count] : {std::pair{"train", 2}, std::pair{"valid", 1}}) {
        std::set<std::string> expected;
        for (int s = 0; s < count; ++s) {
            char base[32];
            std::snprintf(base, sizeof(base), "scene_%06d", s);
            for (const char* tag : {"0001", "0002", "0004", "ref"}) {
                for (const char* feature : {"hdr", "alb", "nrm"}) {
                    expected.insert(std::string(base) + "_" + tag + "." + feature + ".exr");
                }
            }
            expected.insert(std::string(base) + ".json");
        }
        EXPECT_EQ(files_in(dir / split), expected) << split;
    }
    EXPECT_EQ(files_in(dir), (std::set<std::string>{"dataset.json", "train", "valid"}));

    // Half-float RGB images of the size asked for, finite; normals in [-1, 1], albedo in [0, 1].
    for (const char* feature : {"hdr", "alb", "nrm"}) {
        auto img = himalaya::io::read_image(dir / "train" / (std::string("scene_000001_0002.") + feature + ".exr"));
        ASSERT_TRUE(img) << img.error().message;
        EXPECT_EQ(img->width, 24u);
        EXPECT_EQ(img->height, 24u);
        EXPECT_EQ(img->channels, 3u);
        double sum = 0.0;
        for (const float v : img->pixels) {
            ASSERT_TRUE(std::isfinite(v));
            if (std::string(feature) == "nrm") {
                EXPECT_LE(std::abs(v), 1.001f);
            }
            if (std::string(feature) == "alb") {
                EXPECT_GE(v, 0.0f);
            }
            sum += std::abs(v);
        }
        EXPECT_GT(sum, 0.0) << feature << " is all zero";
    }
    // The noisy colour at 1 spp differs from the reference (independent samples).
    EXPECT_NE(bytes_of(dir / "train/scene_000000_0001.hdr.exr"), bytes_of(dir / "train/scene_000000_ref.hdr.exr"));

    const nlohmann::json scene = json_of(dir / "train/scene_000000.json");
    EXPECT_EQ(scene["ref_spp"], 16);
    EXPECT_EQ(scene["split"], "train");
    EXPECT_EQ(scene["dropped"], false);
    EXPECT_EQ(scene["exposure"], 1.0);
    const nlohmann::json manifest = json_of(dir / "dataset.json");
    EXPECT_EQ(manifest["train"].size(), 2u);
    EXPECT_EQ(manifest["valid"].size(), 1u);
    EXPECT_EQ(manifest["dropped"], 0);

    // Resuming renders nothing and leaves the files alone; a removed scene is rendered again, the
    // same bytes (deterministic per seed).
    const std::string before = bytes_of(dir / "train/scene_000001_0004.hdr.exr");
    const auto mtime = fs::last_write_time(dir / "train/scene_000000_ref.hdr.exr");
    ASSERT_EQ(run_dataset(dir, "--scenes 2 --valid 1 --seed 5", &out), 0) << out;
    EXPECT_NE(out.find("0 to render (3 already done)"), std::string::npos) << out;
    EXPECT_EQ(fs::last_write_time(dir / "train/scene_000000_ref.hdr.exr"), mtime);
    fs::remove(dir / "train/scene_000001.json");
    ASSERT_EQ(run_dataset(dir, "--scenes 2 --valid 1 --seed 5", &out), 0) << out;
    EXPECT_NE(out.find("1 to render (2 already done)"), std::string::npos) << out;
    EXPECT_EQ(bytes_of(dir / "train/scene_000001_0004.hdr.exr"), before);
}

TEST(Dataset, ValidationSplitCoversTheHardCasesAndNoisyReferencesAreDropped) {
    const fs::path dir = output_dir();
    std::string out;
    // 8 validation scenes chosen for the hard cases; a --ref-min-psnr no 16-spp reference meets drops
    // every scene (after one longer try) and removes its images.
    ASSERT_EQ(run_command(himalaya_binary().string() + " dataset -o " + dir.string() +
                              " --scenes 1 --valid 8 --size 16 --spp 1 --ref-spp 4 --ref-min-psnr 0",
                          &out),
              0)
        << out;
    EXPECT_NE(out.find("validation covers every hard case"), std::string::npos) << out;
    const nlohmann::json manifest = json_of(dir / "dataset.json");
    for (const char* tag :
         {"glass", "mirror", "glossy", "small-lights", "caustics", "textures", "environment", "dark-interior"}) {
        EXPECT_GE(manifest["valid_hard_cases"].value(tag, 0), 1) << tag;
    }
    const fs::path noisy = output_dir("noisy");
    ASSERT_EQ(run_command(himalaya_binary().string() + " dataset -o " + noisy.string() +
                              " --scenes 1 --valid 1 --size 16 --spp 1 --ref-spp 4 --ref-min-psnr 200",
                          &out),
              0)
        << out;
    EXPECT_NE(out.find("2 dropped"), std::string::npos) << out;
    EXPECT_EQ(files_in(noisy / "train"), (std::set<std::string>{"scene_000000.json"}));
    // Hopeless (200 dB): dropped after the first try, without the longer one.
    const nlohmann::json hopeless = json_of(noisy / "train/scene_000000.json");
    EXPECT_EQ(hopeless["ref_spp"], 4);
    EXPECT_EQ(hopeless["dropped"], true);

    // A threshold 1 dB above the first try's estimate: within reach of the longer try (4 then 8
    // more samples), which is rendered; 6 dB above it: beyond the +4.77 dB that try can give.
    const double first = hopeless["ref_halves_psnr"].get<double>() + 6.02;
    for (const double above : {1.0, 6.0}) {
        const fs::path again = output_dir(above < 2.0 ? "close" : "far");
        ASSERT_EQ(run_command(himalaya_binary().string() + " dataset -o " + again.string() +
                                  " --scenes 1 --valid 1 --size 16 --spp 1 --ref-spp 4 --ref-min-psnr " +
                                  std::to_string(first + above),
                              &out),
                  0)
            << out;
        const nlohmann::json scene = json_of(again / "train/scene_000000.json");
        EXPECT_EQ(scene["ref_spp"], above < 2.0 ? 12 : 4) << above;
        if (above < 2.0) {  // the longer try's halves agree better than the first's
            EXPECT_GT(scene["ref_halves_psnr"].get<double>(), hopeless["ref_halves_psnr"].get<double>());
        } else {
            EXPECT_EQ(scene["dropped"], true);
        }
    }
}

TEST(Dataset, ShardsSplitTheScenesAndTheLastWritesTheManifest) {
    const fs::path dir = output_dir();
    std::string out;
    ASSERT_EQ(run_dataset(dir, "--scenes 2 --valid 1 --shard 0/2", &out), 0) << out;
    // The list is valid 0, train 0, train 1: shard 0 of 2 takes the first and the last.
    EXPECT_NE(out.find("2 to render"), std::string::npos) << out;
    EXPECT_NE(out.find("1 scenes of other shards still to render"), std::string::npos) << out;
    EXPECT_FALSE(fs::exists(dir / "dataset.json"));
    EXPECT_TRUE(fs::exists(dir / "valid/scene_000000.json"));
    EXPECT_FALSE(fs::exists(dir / "train/scene_000000.json"));
    EXPECT_TRUE(fs::exists(dir / "train/scene_000001.json"));
    ASSERT_EQ(run_dataset(dir, "--scenes 2 --valid 1 --shard 1/2", &out), 0) << out;
    EXPECT_NE(out.find("1 to render"), std::string::npos) << out;
    ASSERT_TRUE(fs::exists(dir / "dataset.json"));
    EXPECT_EQ(json_of(dir / "dataset.json")["train"].size(), 2u);
}

TEST(Dataset, EnvDirMapsLightTheScenesAndDenoiseTableReadsTheSplit) {
    const fs::path dir = output_dir();
    fs::create_directories(dir / "maps");
    himalaya::base::HostImage sky(16, 8, 3);
    for (uint32_t y = 0; y < 8; ++y) {
        for (uint32_t x = 0; x < 16; ++x) {
            for (uint32_t c = 0; c < 3; ++c) sky.at(x, y, c) = y < 4 ? 2.0f + float(c) : 0.2f;
        }
    }
    ASSERT_TRUE(himalaya::io::write_image(dir / "maps/stripes.exr", sky));
    std::ofstream(dir / "maps/notes.txt") << "not a map";
    std::string out;
    ASSERT_EQ(run_dataset(dir / "ds", "--scenes 4 --valid 2 --env-dir " + (dir / "maps").string(), &out), 0) << out;
    // Scenes that chose a map (most do) name our file instead of a bundled HDRI.
    int with_map = 0;
    for (const char* split : {"train", "valid"}) {
        for (const auto& e : fs::directory_iterator(dir / "ds" / split)) {
            if (e.path().extension() != ".json") continue;
            const nlohmann::json scene = json_of(e.path());
            for (const auto& line : scene["description"]) {
                const std::string text = line.get<std::string>();
                if (text.rfind("environment: HDRI", 0) == 0) {
                    EXPECT_NE(text.find("stripes.exr"), std::string::npos) << text;
                    ++with_map;
                }
            }
        }
    }
    EXPECT_GE(with_map, 1);
    // An --env-dir without maps fails before anything is written.
    fs::create_directories(dir / "empty");
    EXPECT_EQ(run_dataset(dir / "ds2", "--scenes 1 --env-dir " + (dir / "empty").string(), &out), 2) << out;
    EXPECT_NE(out.find("holds no .exr or .hdr file"), std::string::npos) << out;
    EXPECT_FALSE(fs::exists(dir / "ds2"));

    // scripts/denoise-table: one row per validation scene and spp, noisy input and atrous.
    const std::string table = std::string(HIMALAYA_SOURCE_DIR) + "/scripts/denoise-table " + (dir / "ds").string() +
                              " --spp 4 --denoiser atrous --jobs 2 --himalaya " + himalaya_binary().string();
    ASSERT_EQ(run_command(table + " 2>/dev/null", &out), 0) << out;
    EXPECT_NE(out.find("| scene_000000 |"), std::string::npos) << out;
    EXPECT_NE(out.find("| scene_000001 |"), std::string::npos) << out;
    EXPECT_NE(out.find("| **mean** |"), std::string::npos) << out;
}

TEST(Dataset, BadArgumentsFailWithOneLineBeforeRendering) {
    const fs::path dir = output_dir();
    const std::string base = himalaya_binary().string() + " dataset -o " + (dir / "d").string() + " --scenes 1 ";
    for (const auto& [args, needle] : std::vector<std::pair<std::string, std::string>>{
             {"--size 8", "--size must be in [16, 4096]"},
             {"--spp 4,2", "strictly increasing"},
             {"--spp 1,x", "'x' is not a sample count"},
             {"--spp 0", "'0' is not a sample count"},
             {"--spp 1,64 --ref-spp 64", "--ref-spp must exceed the largest --spp"},
             {"--env-dir /nonexistent", "is not a folder"},
             {"--ref-min-psnr nan", "--ref-min-psnr must be finite"},
             {"--shard 2/2", "--shard '2/2': use I/N"},
             {"--shard 1/x", "--shard '1/x': use I/N"},
         }) {
        std::string out;
        const int code = run_command(base + args, &out);
        EXPECT_EQ(code, 2) << args << ": " << out;
        EXPECT_NE(out.find(needle), std::string::npos) << args << ": " << out;
        EXPECT_FALSE(fs::exists(dir / "d")) << args;
    }
}
