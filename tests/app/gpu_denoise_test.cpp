// `himalaya denoise --denoise-device gpu` and `render --denoise-device gpu` (the Vulkan UNet of
// denoise/gpu, alone and as the engine's GPU stage; the GPU atrous as the engine's GPU stage)
// through the real binary: the same image as the CPU backend, and the bad-argument cases.
#include <himalaya/io/image_io.h>

#include "support/test_paths.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <regex>

namespace fs = std::filesystem;
using himalaya::test::himalaya_binary;
using himalaya::test::output_dir;
using himalaya::test::run_command;

namespace {

// Random-init weights in OIDN's layout (training/export.py): `unet_small`, 9 inputs.
void write_random_weights(const fs::path& path, int seed) {
    std::string out;
    ASSERT_EQ(run_command("/usr/bin/python3 " + std::string(HIMALAYA_SOURCE_DIR) +
                              "/training/export.py --random-init --model unet_small --features hdr,alb,nrm --seed " +
                              std::to_string(seed) + " -o " + path.string(),
                          &out),
              0)
        << out;
}

}  // namespace

TEST(GpuDenoise, MatchesTheCpuUnetThroughTheCli) {
    const fs::path dir = output_dir();
    std::string out;
    // Random weights and a small path-traced image with AOVs.
    ASSERT_NO_FATAL_FAILURE(write_random_weights(dir / "w.tza", 3));
    fs::create_directories(dir / "aov");
    ASSERT_EQ(
        run_command(himalaya_binary().string() + " render --width 48 --height 40 --spp 4 --denoise off -q --aov " +
                        (dir / "aov").string() + " -o " + (dir / "noisy.exr").string(),
                    &out),
        0)
        << out;
    const std::string inputs = " denoise --denoiser unet --weights " + (dir / "w.tza").string() + " -c " +
                               (dir / "aov/color.exr").string() + " -a " + (dir / "aov/albedo.exr").string() + " -n " +
                               (dir / "aov/normal.exr").string() + " --noisy-aux";
    ASSERT_EQ(run_command(himalaya_binary().string() + " --validation" + inputs + " --denoise-device gpu -o " +
                              (dir / "gpu.exr").string(),
                          &out),
              0)
        << out;
    EXPECT_NE(out.find("unet-gpu"), std::string::npos) << out;
    EXPECT_EQ(out.find("validation layer"), std::string::npos) << out;
    ASSERT_EQ(run_command(himalaya_binary().string() + inputs + " -o " + (dir / "cpu.exr").string(), &out), 0) << out;

    auto gpu = himalaya::io::read_image(dir / "gpu.exr");
    auto cpu = himalaya::io::read_image(dir / "cpu.exr");
    ASSERT_TRUE(gpu && cpu);
    ASSERT_EQ(gpu->pixels.size(), cpu->pixels.size());
    // OIDN's --ref rule (oidn-compat.md §7.7).
    double sum = 0.0;
    size_t outliers = 0;
    for (size_t i = 0; i < cpu->pixels.size(); ++i) {
        const double e = cpu->pixels[i], a = gpu->pixels[i];
        const double rel = std::abs(e - a) / (std::abs(e) + std::abs(a) + 0.01);
        sum += rel;
        if (std::abs(e - a) > 0.02 && rel > 0.05) ++outliers;
    }
    EXPECT_LE(sum / double(cpu->pixels.size()), 0.003);
    EXPECT_EQ(outliers, 0u);
}

TEST(GpuDenoise, BadDeviceChoicesFailWithOneLine) {
    const fs::path dir = output_dir();
    std::string out;
    const std::string base =
        himalaya_binary().string() + " denoise -c " + (dir / "none.exr").string() + " -o " + (dir / "o.exr").string();
    EXPECT_EQ(run_command(base + " --denoise-device tpu", &out), 2) << out;
    EXPECT_NE(out.find("--denoise-device must be auto, gpu or cpu"), std::string::npos) << out;
    EXPECT_EQ(run_command(base + " --denoise-device gpu --denoiser atrous", &out), 2) << out;
    EXPECT_NE(out.find("runs the unet denoiser only"), std::string::npos) << out;
    EXPECT_FALSE(fs::exists(dir / "o.exr"));
}

// `render --denoise-device gpu`: the frame's GPU stage gives the CPU worker's image (same weights,
// same samples), the summary says where it ran, and bad choices fail with one line before rendering.
TEST(GpuDenoise, RenderOnTheGpuMatchesTheCpu) {
    const fs::path dir = output_dir();
    std::string out;
    ASSERT_NO_FATAL_FAILURE(write_random_weights(dir / "w.tza", 4));
    const std::string render = himalaya_binary().string() + " --validation render --width 40 --height 28 --spp 4 " +
                               "--denoiser unet --weights " + (dir / "w.tza").string();
    ASSERT_EQ(run_command(render + " --denoise-device gpu -o " + (dir / "gpu.exr").string(), &out), 0) << out;
    EXPECT_NE(out.find("source denoised"), std::string::npos) << out;
    EXPECT_NE(out.find("on the GPU"), std::string::npos) << out;
    EXPECT_EQ(out.find("validation layer"), std::string::npos) << out;
    ASSERT_EQ(run_command(render + " --denoise-device cpu -o " + (dir / "cpu.exr").string(), &out), 0) << out;
    EXPECT_NE(out.find("on the CPU"), std::string::npos) << out;
    // auto on lavapipe (a CPU device): the CPU.
    ASSERT_EQ(run_command(render + " -o " + (dir / "auto.exr").string(), &out), 0) << out;
    EXPECT_NE(out.find("on the CPU"), std::string::npos) << out;

    auto gpu = himalaya::io::read_image(dir / "gpu.exr");
    auto cpu = himalaya::io::read_image(dir / "cpu.exr");
    ASSERT_TRUE(gpu && cpu);
    ASSERT_EQ(gpu->pixels.size(), cpu->pixels.size());
    double sum = 0.0;
    for (size_t i = 0; i < cpu->pixels.size(); ++i) {
        const double e = cpu->pixels[i], a = gpu->pixels[i];
        sum += std::abs(e - a) / (std::abs(e) + std::abs(a) + 0.01);
    }
    EXPECT_LE(sum / double(cpu->pixels.size()), 0.003);

    const std::string bad =
        himalaya_binary().string() + " render --width 8 --height 8 --spp 1 -o " + (dir / "bad.png").string();
    EXPECT_EQ(run_command(bad + " --denoise-device npu", &out), 2) << out;
    EXPECT_NE(out.find("unknown denoise device 'npu' (expected cpu, gpu or auto)"), std::string::npos) << out;
    EXPECT_EQ(run_command(bad + " --denoise-device gpu --denoiser oidn", &out), 2) << out;
    EXPECT_NE(out.find("runs the unet and atrous denoisers only"), std::string::npos) << out;
    EXPECT_FALSE(fs::exists(dir / "bad.png"));
}

// `render --denoise-device gpu` with the default denoiser: the à-trous GPU stage gives the CPU
// worker's image (within fp16 rounding of the denoised image), under validation.
TEST(GpuDenoise, RenderAtrousOnTheGpuMatchesTheCpu) {
    const fs::path dir = output_dir();
    std::string out;
    const std::string render =
        himalaya_binary().string() + " --validation render --width 45 --height 31 --spp 4 --denoiser atrous";
    ASSERT_EQ(run_command(render + " --denoise-device gpu -o " + (dir / "gpu.exr").string(), &out), 0) << out;
    EXPECT_NE(out.find("on the GPU"), std::string::npos) << out;
    EXPECT_EQ(out.find("validation layer"), std::string::npos) << out;
    ASSERT_EQ(run_command(render + " --denoise-device cpu -o " + (dir / "cpu.exr").string(), &out), 0) << out;
    EXPECT_NE(out.find("on the CPU"), std::string::npos) << out;

    auto gpu = himalaya::io::read_image(dir / "gpu.exr");
    auto cpu = himalaya::io::read_image(dir / "cpu.exr");
    ASSERT_TRUE(gpu && cpu);
    ASSERT_EQ(gpu->pixels.size(), cpu->pixels.size());
    double sum = 0.0, worst = 0.0;
    for (size_t i = 0; i < cpu->pixels.size(); ++i) {
        const double e = cpu->pixels[i], a = gpu->pixels[i];
        const double rel = std::abs(e - a) / (std::abs(e) + std::abs(a) + 0.01);
        sum += rel;
        worst = std::max(worst, rel);
    }
    EXPECT_LE(sum / double(cpu->pixels.size()), 3e-4);
    EXPECT_LE(worst, 2e-3);
}

// `bench denoise --denoise-device gpu --denoiser unet --tune` on lavapipe: the portable kernel
// timed (TFLOP/s, memory), and --tune says why there is nothing to tune (no cooperative matrices
// here; the tuning itself is GpuUnetTest.EmulatedFastPathTuneKeepsTheFasterVariantPerLayer).
TEST(GpuDenoise, BenchTimesTheGpuUnetAndSaysWhatItCannotTune) {
    std::string out;
    ASSERT_EQ(run_command(himalaya_binary().string() +
                              " --validation bench denoise --denoise-device gpu --denoiser unet --synthetic-weights "
                              "unet_small --width 32 --height 16 --iterations 1 --tune",
                          &out),
              0)
        << out;
    EXPECT_NE(out.find("unet-gpu portable"), std::string::npos) << out;
    EXPECT_NE(out.find("TFLOP/s (dense network"), std::string::npos) << out;
    EXPECT_NE(out.find("unet-gpu portable: not tuned: gpu unet: the portable kernel has no variants to tune"),
              std::string::npos)
        << out;
    EXPECT_EQ(out.find("validation layer"), std::string::npos) << out;
}

// `bench denoise --coopmat-peak` where no cooperative matrices are (lavapipe): one line naming what
// each extension lacks, exit 3 (unsupported); `devices` names the builds this binary has (the KHR one
// through scripts/setup's trixie glslang, which CI runs).
TEST(GpuDenoise, CoopmatPeakSaysWhyNotAndDevicesNamesTheBuilds) {
    std::string out;
    EXPECT_EQ(run_command(himalaya_binary().string() + " --validation bench denoise --coopmat-peak", &out), 3) << out;
    EXPECT_NE(out.find("himalaya: coopmat peak: no cooperative matrices here: VK_NV_cooperative_matrix is not "
                       "enabled; VK_KHR_cooperative_matrix is not enabled"),
              std::string::npos)
        << out;
    EXPECT_EQ(out.find("validation layer"), std::string::npos) << out;
    ASSERT_EQ(run_command(himalaya_binary().string() + " devices", &out), 0) << out;
    EXPECT_NE(out.find("cooperative matrix: NV no, KHR no"), std::string::npos) << out;
    EXPECT_NE(out.find("GPU UNet fast path built for: VK_NV_cooperative_matrix, VK_KHR_cooperative_matrix"),
              std::string::npos)
        << out;
}

// `bench denoise --denoise-device gpu --denoiser atrous --per-pass`: GPU timestamps of the GPU
// atrous, one line per size (the GPU UNet's code path), then one line per pass.
TEST(GpuDenoise, BenchTimesTheGpuAtrous) {
    std::string out;
    ASSERT_EQ(run_command(himalaya_binary().string() +
                              " --validation bench denoise --denoise-device gpu --denoiser atrous --width 40 "
                              "--height 24 --iterations 2 --per-pass",
                          &out),
              0)
        << out;
    EXPECT_NE(out.find("atrous-gpu"), std::string::npos) << out;
    EXPECT_NE(out.find("40x24"), std::string::npos) << out;
    EXPECT_NE(out.find("ms GPU (p10"), std::string::npos) << out;
    EXPECT_NE(out.find("11 dispatches, 5 passes"), std::string::npos) << out;
    EXPECT_NE(out.find("gpu atrous variance"), std::string::npos) << out;
    EXPECT_NE(out.find("gpu atrous pass + output"), std::string::npos) << out;  // the output step folded in
    EXPECT_NE(out.find("(sum of 11 passes)"), std::string::npos) << out;
    // Every pass line: a finite, non-negative time (a wrong timestamp index would wrap or go negative).
    const std::regex pass_line(R"(\n  gpu atrous [a-z +]+ +([-0-9.e+]+) ms +([-0-9.]+) %)");
    size_t lines = 0;
    for (auto it = std::sregex_iterator(out.begin(), out.end(), pass_line); it != std::sregex_iterator(); ++it) {
        const double ms = std::stod((*it)[1]);
        EXPECT_TRUE(std::isfinite(ms) && ms >= 0.0 && ms < 1e5) << (*it)[0];
        ++lines;
    }
    EXPECT_EQ(lines, 11u) << out;  // one size (40x24), 11 passes
    EXPECT_EQ(out.find("validation layer"), std::string::npos) << out;
}
