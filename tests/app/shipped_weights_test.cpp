// The weights we ship (weights/, issue 12) through the real binary: each variant loads into the C++
// `unet` and gives the trainer's own PyTorch model's output (training/denoise.py) within 1e-3 in the
// PU domain on a path-traced image, the default `unet` finds them without --weights and says which
// file it used, and the 9-input weights denoise a small path-traced image to a higher PSNR and SSIM
// than `atrous`.
#include <himalaya/denoise/unet/unet_transforms.h>
#include <himalaya/io/image_io.h>

#include "support/test_paths.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using himalaya::test::himalaya_binary;
using himalaya::test::output_dir;
using himalaya::test::run_command;

namespace {

const fs::path kWeights = fs::path(HIMALAYA_SOURCE_DIR) / "weights";

struct Variant {
    const char* file;
    bool albedo;
    bool normal;
};
constexpr Variant kVariants[] = {
    {"rt_hdr_alb_nrm.tza", true, true},       {"rt_hdr_alb.tza", true, false},    {"rt_hdr.tza", false, false},
    {"rt_hdr_alb_nrm_small.tza", true, true},  // unet_small: what --quality fast picks
    {"rt_hdr_alb_small.tza", true, false},    {"rt_hdr_small.tza", false, false},
};

// A small path-traced Cornell box with its AOVs (noisy albedo and normal, accumulated with colour).
void render_aov(const fs::path& dir, int spp, uint32_t seed) {
    fs::create_directories(dir);
    std::string out;
    ASSERT_EQ(run_command(himalaya_binary().string() + " render --width 64 --height 48 --spp " + std::to_string(spp) +
                              " --seed " + std::to_string(seed) + " --denoise off -q --aov " + dir.string() + " -o " +
                              (dir / "image.exr").string(),
                          &out),
              0)
        << out;
}

std::string inputs(const fs::path& aov, const Variant& v) {
    std::string s = " -c " + (aov / "color.exr").string();
    if (v.albedo) s += " -a " + (aov / "albedo.exr").string();
    if (v.normal) s += " -n " + (aov / "normal.exr").string();
    return s;
}

// "denoised: PSNR 31.20 dB  SSIM 0.9312 ..." from `himalaya denoise --ref`.
std::pair<double, double> quality(const std::string& out) {
    const size_t at = out.find("denoised: PSNR ");
    if (at == std::string::npos) return {NAN, NAN};
    const size_t ssim = out.find("SSIM ", at);
    return {std::stod(out.substr(at + 15)), ssim == std::string::npos ? NAN : std::stod(out.substr(ssim + 5))};
}

}  // namespace

TEST(ShippedWeights, EachVariantMatchesThePyTorchModelWithin1e3) {
    const fs::path dir = output_dir();
    ASSERT_NO_FATAL_FAILURE(render_aov(dir / "aov", 4, 1));
    for (const Variant& v : kVariants) {
        SCOPED_TRACE(v.file);
        const fs::path weights = kWeights / v.file;
        ASSERT_TRUE(fs::exists(weights)) << weights;
        std::string out;
        const fs::path cpp = dir / (std::string(v.file) + ".pfm");
        ASSERT_EQ(run_command(himalaya_binary().string() + " denoise --denoiser unet --weights " + weights.string() +
                                  inputs(dir / "aov", v) + " --noisy-aux --threads 2 -o " + cpp.string(),
                              &out),
                  0)
            << out;
        const fs::path pu = dir / (std::string(v.file) + ".pu.f32");
        const fs::path exposure_file = dir / (std::string(v.file) + ".exposure");
        ASSERT_EQ(run_command("OMP_NUM_THREADS=2 /usr/bin/python3 " + std::string(HIMALAYA_SOURCE_DIR) +
                                  "/training/denoise.py --weights " + weights.string() + " --color " +
                                  (dir / "aov/color.exr").string() +
                                  (v.albedo ? " --albedo " + (dir / "aov/albedo.exr").string() : "") +
                                  (v.normal ? " --normal " + (dir / "aov/normal.exr").string() : "") + " --output " +
                                  (dir / "torch.exr").string() + " --pu-output " + pu.string() + " --exposure-out " +
                                  exposure_file.string(),
                              &out),
                  0)
            << out;
        auto ours = himalaya::io::read_image(cpp);
        ASSERT_TRUE(ours) << ours.error().message;
        float exposure = 0.0f;
        std::ifstream(exposure_file) >> exposure;
        ASSERT_GT(exposure, 0.0f);
        std::vector<float> torch_pu(size_t(ours->width) * ours->height * 3);
        std::ifstream(pu, std::ios::binary)
            .read(reinterpret_cast<char*>(torch_pu.data()), std::streamsize(torch_pu.size() * sizeof(float)));
        himalaya::denoise::ColorTransform transform;
        transform.input_scale = exposure;
        transform.output_scale = 1.0f / exposure;
        float worst = 0.0f, peak = 0.0f;
        for (uint32_t y = 0; y < ours->height; ++y) {
            for (uint32_t x = 0; x < ours->width; ++x) {
                for (uint32_t c = 0; c < 3; ++c) {
                    const float a = transform.encode(ours->at(x, y, c));
                    const float b = torch_pu[(size_t(y) * ours->width + x) * 3 + c];
                    worst = std::max(worst, std::abs(a - b));
                    peak = std::max(peak, b);
                }
            }
        }
        EXPECT_LT(worst, 1e-3f);
        EXPECT_GT(peak, 0.05f) << "a degenerate (dark) output proves nothing";
        std::printf("%s: max |C++ - PyTorch| %.2e in PU (exposure %.3f)\n", v.file, double(worst), double(exposure));
    }
}

TEST(ShippedWeights, UnetIsFoundWithoutWeightsAndBeatsAtrous) {
    const fs::path dir = output_dir();
    ASSERT_NO_FATAL_FAILURE(render_aov(dir / "noisy", 8, 3));
    ASSERT_NO_FATAL_FAILURE(render_aov(dir / "ref", 1024, 9));
    const std::string denoise = himalaya_binary().string() + " denoise" + inputs(dir / "noisy", kVariants[0]) +
                                " --noisy-aux --threads 2 --ref " + (dir / "ref/color.exr").string();
    const std::string base = "env -u HIMALAYA_WEIGHTS " + denoise;
    std::string out;
    ASSERT_EQ(run_command(base + " --denoiser unet -o " + (dir / "unet.exr").string(), &out), 0) << out;
    // The CLI names the file it found (the source tree's weights/ for this build).
    EXPECT_NE(out.find("rt_hdr_alb_nrm.tza"), std::string::npos) << out;
    const auto [unet_psnr, unet_ssim] = quality(out);
    ASSERT_EQ(run_command(base + " --denoiser atrous -o " + (dir / "atrous.exr").string(), &out), 0) << out;
    const auto [atrous_psnr, atrous_ssim] = quality(out);
    // --quality fast: the small network, found the same way, also beats atrous.
    ASSERT_EQ(run_command(base + " --denoiser unet --quality fast -o " + (dir / "fast.exr").string(), &out), 0) << out;
    EXPECT_NE(out.find("rt_hdr_alb_nrm_small.tza"), std::string::npos) << out;
    const auto [fast_psnr, fast_ssim] = quality(out);
    // render --quality fast: the renderer's unet (colour + albedo + normal) takes the same file.
    ASSERT_EQ(run_command("env -u HIMALAYA_WEIGHTS " + himalaya_binary().string() +
                              " render --width 32 --height 24 --spp 2 --denoiser unet --quality fast -o " +
                              (dir / "fast.png").string(),
                          &out),
              0)
        << out;
    EXPECT_NE(out.find("weights/rt_hdr_alb_nrm_small.tza"), std::string::npos) << out;
    // A HIMALAYA_WEIGHTS that names nothing is a one-line error, not a quiet use of the shipped weights.
    const fs::path nowhere = dir / "nowhere.tza";
    EXPECT_NE(run_command("HIMALAYA_WEIGHTS=" + nowhere.string() + " " + denoise + " --denoiser unet -o " +
                              (dir / "wrong.exr").string(),
                          &out),
              0);
    EXPECT_NE(out.find("HIMALAYA_WEIGHTS is '" + nowhere.string() + "', which does not exist"), std::string::npos)
        << out;
    EXPECT_FALSE(fs::exists(dir / "wrong.exr"));
    std::printf(
        "8 spp, 64x48 Cornell box: unet %.2f dB / SSIM %.4f, unet_small %.2f dB / SSIM %.4f, atrous %.2f dB "
        "/ SSIM %.4f\n",
        unet_psnr, unet_ssim, fast_psnr, fast_ssim, atrous_psnr, atrous_ssim);
    EXPECT_GT(unet_psnr, atrous_psnr + 1.0);
    EXPECT_GT(unet_ssim, atrous_ssim);
    EXPECT_GT(fast_psnr, atrous_psnr + 1.0);
    EXPECT_GT(fast_ssim, atrous_ssim);
}
