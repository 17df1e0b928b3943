// `himalaya denoise --denoise-device gpu` (the Vulkan UNet of denoise/gpu) through the real binary:
// the same image as the CPU unet within OIDN's --ref rule, and its bad-argument cases.
#include <himalaya/io/image_io.h>

#include "support/test_paths.h"

#include <gtest/gtest.h>

#include <cmath>

namespace fs = std::filesystem;
using himalaya::test::himalaya_binary;
using himalaya::test::output_dir;
using himalaya::test::run_command;

TEST(GpuDenoise, MatchesTheCpuUnetThroughTheCli) {
    const fs::path dir = output_dir();
    std::string out;
    // Random-init weights in OIDN's layout (training/export.py), a small path-traced image with AOVs.
    ASSERT_EQ(
        run_command("/usr/bin/python3 " + std::string(HIMALAYA_SOURCE_DIR) +
                        "/training/export.py --random-init --model unet_small --features hdr,alb,nrm --seed 3 -o " +
                        (dir / "w.tza").string(),
                    &out),
        0)
        << out;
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
    EXPECT_NE(out.find("--denoise-device must be cpu or gpu"), std::string::npos) << out;
    EXPECT_EQ(run_command(base + " --denoise-device gpu --denoiser atrous", &out), 2) << out;
    EXPECT_NE(out.find("runs the unet denoiser only"), std::string::npos) << out;
    EXPECT_FALSE(fs::exists(dir / "o.exr"));
}
