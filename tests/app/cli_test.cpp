// End-to-end tests of the real `himalaya` binary: the commands users run, their outputs and every
// bad-input case they handle (one clear line, non-zero exit, no output file).
#include <himalaya/base/image_metrics.h>
#include <himalaya/io/image_io.h>
#include <himalaya/passes/tonemap_operators.h>
#ifdef HIMALAYA_HAS_OCIO
#include <himalaya/passes/ocio_display.h>
#endif

#include "support/test_paths.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <regex>

namespace fs = std::filesystem;
using himalaya::test::himalaya_binary;
using himalaya::test::output_dir;
using himalaya::test::run_command;

namespace {

struct CommandResult {
    int code = -1;
    std::string output;
};

CommandResult run_himalaya(const std::string& args) {
    CommandResult r;
    r.code = run_command(himalaya_binary().string() + " " + args, &r.output);
    return r;
}

// The last line of output (the error line of a failed command).
std::string last_line(const std::string& text) {
    std::string t = text;
    while (!t.empty() && t.back() == '\n') t.pop_back();
    const size_t nl = t.rfind('\n');
    return nl == std::string::npos ? t : t.substr(nl + 1);
}

void expect_bad_input(const CommandResult& r, const std::string& needle, const fs::path& must_not_exist = {}) {
    EXPECT_NE(r.code, 0) << r.output;
    EXPECT_NE(r.code, 139) << "crashed: " << r.output;
    EXPECT_NE(r.output.find("himalaya: "), std::string::npos) << r.output;
    EXPECT_NE(last_line(r.output).find(needle), std::string::npos) << "wanted '" << needle << "' in: " << r.output;
    if (!must_not_exist.empty()) {
        EXPECT_FALSE(fs::exists(must_not_exist)) << must_not_exist;
    }
}

double psnr_from(const std::string& text, const std::string& label) {
    const std::regex re(label + R"(:\s+PSNR ([0-9.]+) dB\s+SSIM ([0-9.]+))");
    std::smatch m;
    if (!std::regex_search(text, m, re)) return -1.0;
    return std::stod(m[1]);
}

double ssim_from(const std::string& text, const std::string& label) {
    const std::regex re(label + R"(:\s+PSNR ([0-9.]+) dB\s+SSIM ([0-9.]+))");
    std::smatch m;
    if (!std::regex_search(text, m, re)) return -1.0;
    return std::stod(m[2]);
}

}  // namespace

TEST(Cli, DevicesListsLavapipeWithNoValidationMessages) {
    const CommandResult r = run_himalaya("--validation devices");
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_NE(r.output.find("llvmpipe"), std::string::npos);
    EXPECT_NE(r.output.find("descriptor indexing: no"), std::string::npos);
    EXPECT_NE(r.output.find("validation messages: 0"), std::string::npos) << r.output;
}

TEST(Cli, RenderCornellPngThroughTheWholePipeline) {
    const fs::path dir = output_dir();
    const fs::path png = dir / "cornell.png";
    const CommandResult r = run_himalaya("render --width 64 --height 48 --spp 8 -o " + png.string());
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_NE(r.output.find("source denoised"), std::string::npos) << r.output;
    auto img = himalaya::io::read_image(png);
    ASSERT_TRUE(img) << img.error().message;
    EXPECT_EQ(img->width, 64u);
    EXPECT_EQ(img->height, 48u);
    // Red wall left, green wall right (display-encoded values); the 4:3 frame shows black beside the box.
    EXPECT_GT(img->at(13, 24, 0), img->at(13, 24, 1) + 0.1f);
    EXPECT_GT(img->at(50, 24, 1), img->at(50, 24, 0) + 0.1f);
    // The directory holds only the output: no temp files left behind.
    EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
}

TEST(Cli, RenderFurnaceExrIsEnergyConserving) {
    const fs::path exr = output_dir() / "furnace.exr";
    const CommandResult r =
        run_himalaya("render --scene furnace --width 48 --height 48 --spp 4 --denoise off -o " + exr.string());
    ASSERT_EQ(r.code, 0) << r.output;
    auto img = himalaya::io::read_image(exr);
    ASSERT_TRUE(img) << img.error().message;
    EXPECT_NEAR(img->at(24, 24, 0), 0.5f, 0.0025f);  // sphere centre
    EXPECT_FLOAT_EQ(img->at(1, 1, 1), 1.0f);         // background = environment
}

TEST(Cli, RenderRasterAndAovs) {
    const fs::path dir = output_dir();
    const CommandResult raster =
        run_himalaya("render --mode raster --width 64 --height 48 -o " + (dir / "raster.png").string());
    ASSERT_EQ(raster.code, 0) << raster.output;
    EXPECT_TRUE(fs::exists(dir / "raster.png"));
    const fs::path aov = dir / "aov";
    fs::create_directories(aov);
    const CommandResult pt = run_himalaya("render --width 40 --height 30 --spp 2 --denoise off --aov " + aov.string() +
                                          " -o " + (dir / "pt.pfm").string());
    ASSERT_EQ(pt.code, 0) << pt.output;
    for (const char* name : {"color", "albedo", "normal"}) {
        for (const char* ext : {".exr", ".pfm"}) {
            auto img = himalaya::io::read_image(aov / (std::string(name) + ext));
            ASSERT_TRUE(img) << name << ext;
            EXPECT_EQ(img->width, 40u);
        }
    }
    auto pfm = himalaya::io::read_image(dir / "pt.pfm");
    ASSERT_TRUE(pfm);
    EXPECT_EQ(pfm->channels, 3u);
}

TEST(Cli, RenderBadInputs) {
    const fs::path dir = output_dir();
    expect_bad_input(run_himalaya("render --scene nosuch -o " + (dir / "a.png").string()), "nosuch", dir / "a.png");
    expect_bad_input(run_himalaya("render -o " + (dir / "a.jpg").string()), "unsupported extension", dir / "a.jpg");
    expect_bad_input(run_himalaya("render -o " + (dir / "missing" / "a.png").string()), "does not exist");
    expect_bad_input(run_himalaya("render --spp 0 -o " + (dir / "a.png").string()), "spp", dir / "a.png");
    expect_bad_input(run_himalaya("render --width 0 --height 8 -o " + (dir / "a.png").string()), "out of range",
                     dir / "a.png");
    expect_bad_input(run_himalaya("render --mode magic -o " + (dir / "a.png").string()), "--mode", dir / "a.png");
    expect_bad_input(run_himalaya("render --denoiser nope -o " + (dir / "a.png").string()), "nope", dir / "a.png");
    expect_bad_input(run_himalaya("render --denoiser unet --weights " + (dir / "none.tza").string() + " -o " +
                                  (dir / "a.png").string()),
                     "none.tza", dir / "a.png");
    expect_bad_input(run_himalaya("render --device no-such-gpu -o " + (dir / "a.png").string()), "no-such-gpu",
                     dir / "a.png");
    std::ofstream(dir / "broken.gltf") << "{ \"asset\": {\"version\": \"2.0\"}, \"meshes\": [{\"primitives\": "
                                          "[{\"attributes\": {\"POSITION\": 7}}]}] }";
    expect_bad_input(
        run_himalaya("render --scene " + (dir / "broken.gltf").string() + " -o " + (dir / "a.png").string()),
        "broken.gltf", dir / "a.png");
    expect_bad_input(run_himalaya("render --bogus-flag"), "bogus");
    expect_bad_input(run_himalaya("render --tonemap filmic -o " + (dir / "a.png").string()),
                     "valid: aces, aces-hill, agx, pbr-neutral, reinhard, none", dir / "a.png");
    EXPECT_EQ(run_himalaya("render --tonemap filmic -o " + (dir / "a.png").string()).code, 2);
    expect_bad_input(run_himalaya("render --exposure bright -o " + (dir / "a.png").string()), "--exposure",
                     dir / "a.png");
    expect_bad_input(run_himalaya("render --quality turbo -o " + (dir / "a.png").string()),
                     "unknown denoise quality 'turbo' (available: fast, balanced, high)", dir / "a.png");
}

TEST(Cli, TonemapMatchesTheCpuReference) {
    const fs::path dir = output_dir();
    himalaya::base::HostImage hdr(16, 4, 3);
    const float values[] = {0.0f, 0.01f, 0.18f, 1.0f, 4.0f, 100.0f, 1e4f, -1.0f};
    for (size_t i = 0; i < hdr.pixels.size(); ++i) hdr.pixels[i] = values[i % 8] * float(1 + i % 3);
    ASSERT_TRUE(himalaya::io::write_image(dir / "in.exr", hdr));
    const CommandResult r =
        run_himalaya("tonemap " + (dir / "in.exr").string() + " --ev 1 -o " + (dir / "out.png").string());
    ASSERT_EQ(r.code, 0) << r.output;
    auto png = himalaya::io::read_image(dir / "out.png");
    ASSERT_TRUE(png);
    for (uint32_t y = 0; y < hdr.height; ++y) {
        for (uint32_t x = 0; x < hdr.width; ++x) {
            for (uint32_t c = 0; c < 3; ++c) {
                const int want = himalaya::base::aces_tonemap_srgb8(hdr.at(x, y, c), 2.0f);
                const int got = int(std::lround(png->at(x, y, c) * 255.0f));
                EXPECT_LE(std::abs(want - got), 1) << x << "," << y << "," << c;
            }
        }
    }
}

TEST(Cli, TonemapOperatorsMatchTheirCpuReferences) {
    const fs::path dir = output_dir();
    himalaya::base::HostImage hdr(16, 4, 3);
    const float values[] = {0.0f, 0.01f, 0.18f, 1.0f, 4.0f, 100.0f, 1e4f, -1.0f};
    for (size_t i = 0; i < hdr.pixels.size(); ++i) hdr.pixels[i] = values[i % 8] * float(1 + i % 3) * 0.7f;
    ASSERT_TRUE(himalaya::io::write_image(dir / "in.exr", hdr));
    struct Case {
        std::string flags;
        himalaya::passes::TonemapSettings settings;
    };
    std::vector<Case> cases;
    for (const auto op : himalaya::passes::kTonemapOperators) {
        himalaya::passes::TonemapSettings s;
        s.op = op;
        cases.push_back({std::string("--tonemap ") + himalaya::passes::tonemap_operator_name(op), s});
    }
    cases.push_back({"--tonemap agx --agx-look punchy", cases[2].settings});
    cases.back().settings.agx_look = himalaya::passes::AgxLook::kPunchy;
    cases.push_back({"--tonemap reinhard --reinhard-white 9", cases[4].settings});
    cases.back().settings.reinhard_white = 9.0f;
    for (const Case& c : cases) {
        for (const char* dither : {"", " --no-dither"}) {
            const fs::path out = dir / "op.png";
            fs::remove(out);
            const CommandResult r = run_himalaya("tonemap " + (dir / "in.exr").string() + " --ev 1 " + c.flags +
                                                 dither + " -o " + out.string());
            ASSERT_EQ(r.code, 0) << c.flags << ": " << r.output;
            auto png = himalaya::io::read_image(out);
            ASSERT_TRUE(png);
            for (uint32_t y = 0; y < hdr.height; ++y) {
                for (uint32_t x = 0; x < hdr.width; ++x) {
                    const himalaya::passes::Rgb want = himalaya::passes::tonemap_reference(
                        {hdr.at(x, y, 0), hdr.at(x, y, 1), hdr.at(x, y, 2)}, 2.0, c.settings);
                    const double w[3] = {want.r, want.g, want.b};
                    for (uint32_t ch = 0; ch < 3; ++ch) {
                        const int got = int(std::lround(png->at(x, y, ch) * 255.0f));
                        EXPECT_LE(std::abs(int(himalaya::passes::srgb8_reference(w[ch])) - got), 1)
                            << c.flags << dither << " at " << x << "," << y << "," << ch;
                    }
                }
            }
        }
    }
}

TEST(Cli, TonemapAutoExposureMatchesTheReference) {
    // A dim image (mean luminance ~0.01): --exposure auto brings its log-average to mid grey, --ev
    // compensates on top.
    const fs::path dir = output_dir();
    himalaya::base::HostImage hdr(40, 24, 3);
    for (uint32_t y = 0; y < hdr.height; ++y) {
        for (uint32_t x = 0; x < hdr.width; ++x) {
            const float v = 0.002f * std::exp2(float(x) / 8.0f) * (1.0f + 0.1f * float(y % 3));
            hdr.at(x, y, 0) = v;
            hdr.at(x, y, 1) = v * 0.8f;
            hdr.at(x, y, 2) = v * 1.3f;
        }
    }
    ASSERT_TRUE(himalaya::io::write_image(dir / "dim.exr", hdr));
    std::vector<float> lum;
    for (uint32_t y = 0; y < hdr.height; ++y) {
        for (uint32_t x = 0; x < hdr.width; ++x) {
            lum.push_back(himalaya::base::kLuminanceR * hdr.at(x, y, 0) +
                          himalaya::base::kLuminanceG * hdr.at(x, y, 1) +
                          himalaya::base::kLuminanceB * hdr.at(x, y, 2));
        }
    }
    for (const float ev : {0.0f, -1.0f}) {
        const fs::path out = dir / "auto.png";
        const CommandResult r = run_himalaya("tonemap " + (dir / "dim.exr").string() + " --exposure auto --ev " +
                                             std::to_string(ev) + " --no-dither -o " + out.string());
        ASSERT_EQ(r.code, 0) << r.output;
        auto png = himalaya::io::read_image(out);
        ASSERT_TRUE(png);
        himalaya::passes::TonemapSettings s;
        s.auto_exposure.enabled = true;
        s.auto_exposure.compensation_ev = ev;
        const double exposure = himalaya::passes::auto_exposure_reference(lum, s.auto_exposure);
        EXPECT_GT(exposure, 8.0);  // the image is dim
        int worst = 0;
        for (uint32_t y = 0; y < hdr.height; ++y) {
            for (uint32_t x = 0; x < hdr.width; ++x) {
                const auto want = himalaya::passes::tonemap_reference(
                    {hdr.at(x, y, 0), hdr.at(x, y, 1), hdr.at(x, y, 2)}, exposure, s);
                const double w[3] = {want.r, want.g, want.b};
                for (uint32_t c = 0; c < 3; ++c) {
                    const int got = int(std::lround(png->at(x, y, c) * 255.0f));
                    worst = std::max(worst, std::abs(int(himalaya::passes::srgb8_reference(w[c])) - got));
                }
            }
        }
        EXPECT_LE(worst, 1) << "ev " << ev;
    }
}

TEST(Cli, TonemapPqWritesHdr10Png16) {
    const fs::path dir = output_dir();
    himalaya::base::HostImage hdr(16, 4, 3);
    const float values[] = {0.0f, 0.01f, 0.18f, 1.0f, 4.0f, 20.0f, 100.0f, 1e4f};
    for (size_t i = 0; i < hdr.pixels.size(); ++i) hdr.pixels[i] = values[i % 8] * (0.5f + 0.25f * float(i % 3));
    ASSERT_TRUE(himalaya::io::write_image(dir / "in.exr", hdr));
    const fs::path out = dir / "pq.png";
    const CommandResult r = run_himalaya("tonemap " + (dir / "in.exr").string() +
                                         " --output-transform pq --paper-white 100 -o " + out.string());
    ASSERT_EQ(r.code, 0) << r.output;
    std::ifstream file(out, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
    EXPECT_EQ(bytes[24], 16) << "bit depth";
    const size_t cicp = bytes.find("cICP");
    ASSERT_NE(cicp, std::string::npos);
    EXPECT_EQ(bytes.substr(cicp + 4, 4), std::string("\x09\x10\x00\x01", 4));  // BT.2020, PQ, RGB, full
    auto png = himalaya::io::read_image(out);
    ASSERT_TRUE(png);
    himalaya::passes::TonemapSettings s;
    s.op = himalaya::passes::TonemapOperator::kNone;  // the default with --output-transform pq
    s.output = himalaya::passes::OutputTransform::kPq;
    s.paper_white_nits = 100.0f;
    for (uint32_t y = 0; y < hdr.height; ++y) {
        for (uint32_t x = 0; x < hdr.width; ++x) {
            const auto want =
                himalaya::passes::tonemap_hdr_reference({hdr.at(x, y, 0), hdr.at(x, y, 1), hdr.at(x, y, 2)}, 1.0, s);
            const double w[3] = {want.r, want.g, want.b};
            for (uint32_t c = 0; c < 3; ++c) EXPECT_NEAR(png->at(x, y, c), w[c], 4.0 / 65535.0) << x << "," << c;
        }
    }
    expect_bad_input(run_himalaya("tonemap " + (dir / "in.exr").string() + " --output-transform hlg -o " +
                                  (dir / "bad.png").string()),
                     "--output-transform", dir / "bad.png");
    expect_bad_input(run_himalaya("tonemap " + (dir / "in.exr").string() +
                                  " --output-transform pq --paper-white 0 -o " + (dir / "bad.png").string()),
                     "--paper-white", dir / "bad.png");
}

TEST(Cli, RenderDisplayFlagsMatchTheHdrOutput) {
    // The PNG of `render` is the display transform of the HDR image it would write as EXR.
    const fs::path dir = output_dir();
    const std::string common = "render --mode raster --width 48 --height 40 --no-dither ";
    const CommandResult hdr_run = run_himalaya(common + "-o " + (dir / "r.exr").string());
    ASSERT_EQ(hdr_run.code, 0) << hdr_run.output;
    auto hdr = himalaya::io::read_image(dir / "r.exr");
    ASSERT_TRUE(hdr);
    std::vector<float> lum;
    for (uint32_t y = 0; y < hdr->height; ++y) {
        for (uint32_t x = 0; x < hdr->width; ++x) {
            lum.push_back(himalaya::base::kLuminanceR * hdr->at(x, y, 0) +
                          himalaya::base::kLuminanceG * hdr->at(x, y, 1) +
                          himalaya::base::kLuminanceB * hdr->at(x, y, 2));
        }
    }
    for (const std::string flags : {"--tonemap pbr-neutral --ev 0.5", "--tonemap agx --exposure auto --ev -0.5"}) {
        const fs::path png = dir / "r.png";
        const CommandResult r = run_himalaya(common + flags + " -o " + png.string());
        ASSERT_EQ(r.code, 0) << r.output;
        auto img = himalaya::io::read_image(png);
        ASSERT_TRUE(img);
        himalaya::passes::TonemapSettings s;
        s.op = flags.find("agx") != std::string::npos ? himalaya::passes::TonemapOperator::kAgx
                                                      : himalaya::passes::TonemapOperator::kPbrNeutral;
        double exposure = std::exp2(0.5);
        if (flags.find("auto") != std::string::npos) {
            s.auto_exposure.enabled = true;
            s.auto_exposure.compensation_ev = -0.5f;
            exposure = himalaya::passes::auto_exposure_reference(lum, s.auto_exposure);
        }
        int worst = 0;
        for (uint32_t y = 0; y < hdr->height; ++y) {
            for (uint32_t x = 0; x < hdr->width; ++x) {
                const auto want = himalaya::passes::tonemap_reference(
                    {hdr->at(x, y, 0), hdr->at(x, y, 1), hdr->at(x, y, 2)}, exposure, s);
                const double w[3] = {want.r, want.g, want.b};
                for (uint32_t c = 0; c < 3; ++c) {
                    worst = std::max(worst, std::abs(int(himalaya::passes::srgb8_reference(w[c])) -
                                                     int(std::lround(img->at(x, y, c) * 255.0f))));
                }
            }
        }
        EXPECT_LE(worst, 1) << flags;
    }
}

#ifdef HIMALAYA_HAS_OCIO
namespace {
const char* const kBlenderConfig = "/usr/share/blender/datafiles/colormanagement/config.ocio";
}

TEST(Cli, TonemapOcioMatchesOpenColorIoWithin2Lsb) {
    ASSERT_TRUE(fs::exists(kBlenderConfig)) << "scripts/setup installs blender-data";
    const fs::path dir = output_dir();
    himalaya::base::HostImage hdr(32, 8, 3);
    for (size_t i = 0; i < hdr.pixel_count(); ++i) {
        const float v = 0.001f * std::exp2(float(i % 32) * 0.6f);
        hdr.pixels[i * 3] = v;
        const size_t row = i / 32;
        hdr.pixels[i * 3 + 1] = v * (0.3f + 0.1f * float(row));
        hdr.pixels[i * 3 + 2] = v * 0.5f;
    }
    ASSERT_TRUE(himalaya::io::write_image(dir / "in.exr", hdr));
    const std::string config = std::string("'") + kBlenderConfig + "'";
    struct Case {
        std::string flags;
        himalaya::passes::OcioDisplaySettings settings;
    };
    const Case cases[] = {
        {"--ocio-config " + config + " --ocio-view Filmic --ocio-look 'Medium High Contrast'",
         {kBlenderConfig, "sRGB", "Filmic", "Medium High Contrast", 65}},
        {"--tonemap ocio --ocio-config " + config + " --ocio-display sRGB --ocio-view Standard",
         {kBlenderConfig, "sRGB", "Standard", "", 65}},
    };
    for (const Case& c : cases) {
        const fs::path out = dir / "ocio.png";
        const CommandResult r = run_himalaya("tonemap " + (dir / "in.exr").string() + " " + c.flags +
                                             " --ev 1 --no-dither -o " + out.string());
        ASSERT_EQ(r.code, 0) << r.output;
        auto png = himalaya::io::read_image(out);
        ASSERT_TRUE(png);
        std::vector<float> exposed(hdr.pixels.begin(), hdr.pixels.end());
        for (float& v : exposed) v *= 2.0f;
        auto want = himalaya::passes::apply_ocio_display_cpu(c.settings, exposed);
        ASSERT_TRUE(want) << want.error().message;
        int worst = 0;
        for (size_t i = 0; i < hdr.pixel_count(); ++i) {
            for (int ch = 0; ch < 3; ++ch) {
                const int w = int(std::lround(std::clamp((*want)[i * 3 + ch], 0.0f, 1.0f) * 255.0f));
                worst = std::max(worst, std::abs(w - int(std::lround(png->pixels[i * png->channels + ch] * 255.0f))));
            }
        }
        EXPECT_LE(worst, 2) << c.flags;
    }
    // $OCIO stands in for --ocio-config.
    const fs::path out = dir / "env.png";
    const int env = run_command("OCIO=" + config + " " + himalaya_binary().string() + " tonemap " +
                                    (dir / "in.exr").string() + " --tonemap ocio -o " + out.string(),
                                nullptr);
    EXPECT_EQ(env, 0);
    EXPECT_TRUE(fs::exists(out));
}

TEST(Cli, OcioBadInputs) {
    const fs::path dir = output_dir();
    himalaya::base::HostImage ok(4, 4, 3, 0.5f);
    ASSERT_TRUE(himalaya::io::write_image(dir / "ok.exr", ok));
    const std::string in = (dir / "ok.exr").string() + " -o " + (dir / "o.png").string();
    const std::string config = std::string(" --ocio-config '") + kBlenderConfig + "'";
    expect_bad_input(run_himalaya("tonemap " + in + config + " --ocio-view Bogus"),
                     "valid: Standard, Filmic, Filmic Log, Raw, False Color", dir / "o.png");
    expect_bad_input(run_himalaya("tonemap " + in + config + " --ocio-display Cinema"), "valid: sRGB, XYZ, None",
                     dir / "o.png");
    expect_bad_input(run_himalaya("tonemap " + in + config + " --ocio-look Punchy"), "Medium High Contrast",
                     dir / "o.png");
    expect_bad_input(run_himalaya("tonemap " + in + " --ocio-config " + (dir / "ok.exr").string()), "ok.exr",
                     dir / "o.png");
    expect_bad_input(run_himalaya("tonemap " + in + " --ocio-config /nonexistent/config.ocio"),
                     "/nonexistent/config.ocio", dir / "o.png");
    expect_bad_input(run_himalaya("tonemap " + in + config + " --tonemap agx"), "cannot be combined", dir / "o.png");
    std::string out;
    EXPECT_EQ(
        run_command("env -u OCIO " + himalaya_binary().string() + " tonemap " + in + " --tonemap ocio 2>&1", &out), 2);
    EXPECT_NE(out.find("$OCIO"), std::string::npos) << out;
    EXPECT_EQ(run_himalaya("tonemap " + in + config + " --ocio-view Bogus").code, 2);
    expect_bad_input(run_himalaya("render" + config + " --ocio-view Bogus -o " + (dir / "r.png").string()),
                     "valid: Standard", dir / "r.png");
}
#endif

TEST(Cli, TonemapBadInputs) {
    const fs::path dir = output_dir();
    {
        himalaya::base::HostImage ok(4, 4, 3, 0.5f);
        ASSERT_TRUE(himalaya::io::write_image(dir / "flags.exr", ok));
        const std::string in = (dir / "flags.exr").string() + " -o " + (dir / "o.png").string();
        expect_bad_input(run_himalaya("tonemap " + in + " --tonemap bogus"),
                         "valid: aces, aces-hill, agx, pbr-neutral, reinhard, none", dir / "o.png");
        expect_bad_input(run_himalaya("tonemap " + in + " --tonemap agx --agx-look golden"), "valid: none, punchy",
                         dir / "o.png");
        expect_bad_input(run_himalaya("tonemap " + in + " --tonemap reinhard --reinhard-white 0"), "--reinhard-white",
                         dir / "o.png");
        EXPECT_EQ(run_himalaya("tonemap " + in + " --tonemap bogus").code, 2);
        expect_bad_input(run_himalaya("tonemap " + in + " --exposure sometimes"), "--exposure", dir / "o.png");
        expect_bad_input(run_himalaya("tonemap " + in + " --exposure auto --exposure-key median"), "--exposure-key",
                         dir / "o.png");
        expect_bad_input(run_himalaya("tonemap " + in + " --exposure auto --exposure-percentile 1.5"),
                         "--exposure-percentile", dir / "o.png");
        expect_bad_input(run_himalaya("tonemap " + in + " --exposure-adaptation -1"), "--exposure-adaptation",
                         dir / "o.png");
    }
    expect_bad_input(run_himalaya("tonemap " + (dir / "none.exr").string() + " -o " + (dir / "o.png").string()),
                     "none.exr", dir / "o.png");
    std::ofstream(dir / "text.exr") << "this is not an EXR file";
    expect_bad_input(run_himalaya("tonemap " + (dir / "text.exr").string() + " -o " + (dir / "o.png").string()),
                     "text.exr", dir / "o.png");
    std::ofstream(dir / "trunc.pfm") << "PF\n4 4\n-1.0\n1234";
    expect_bad_input(run_himalaya("tonemap " + (dir / "trunc.pfm").string() + " -o " + (dir / "o.png").string()),
                     "trunc.pfm", dir / "o.png");
    expect_bad_input(run_himalaya("tonemap " + (dir / "in.png").string() + " -o " + (dir / "o.png").string()),
                     ".exr or .pfm");
    himalaya::base::HostImage hdr(4, 4, 3, 1.0f);
    ASSERT_TRUE(himalaya::io::write_image(dir / "ok.exr", hdr));
    expect_bad_input(run_himalaya("tonemap " + (dir / "ok.exr").string() + " -o " + (dir / "o.jpg").string()), ".png",
                     dir / "o.jpg");
    expect_bad_input(run_himalaya("tonemap " + (dir / "ok.exr").string()), "--output");
}

// The à-trous backend must clearly beat the noisy input on real path-traced images, measured by
// `himalaya denoise --ref` against a high-sample reference rendered by the same binary.
TEST(Cli, DenoiseBeatsNoisyInputOnPathTracedCornell) {
    const fs::path dir = output_dir();
    const std::string size = "--width 96 --height 96 ";
    ASSERT_EQ(run_himalaya("render " + size + "--spp 256 --denoise off -q -o " + (dir / "ref.exr").string()).code, 0);
    fs::create_directories(dir / "aov");
    ASSERT_EQ(run_himalaya("render " + size + "--spp 8 --seed 3 --denoise off -q --aov " + (dir / "aov").string() +
                           " -o " + (dir / "noisy.exr").string())
                  .code,
              0);
    const std::string aov = (dir / "aov").string();
    const CommandResult r =
        run_himalaya("denoise --color " + aov + "/color.pfm --albedo " + aov + "/albedo.exr --normal " + aov +
                     "/normal.exr --ref " + (dir / "ref.exr").string() + " -o " + (dir / "den.exr").string());
    ASSERT_EQ(r.code, 0) << r.output;
    const double in_psnr = psnr_from(r.output, "input"), out_psnr = psnr_from(r.output, "denoised");
    const double in_ssim = ssim_from(r.output, "input"), out_ssim = ssim_from(r.output, "denoised");
    ASSERT_GT(in_psnr, 0.0) << r.output;
    // Measured here: 24.2 → 29.5 dB, SSIM 0.60 → 0.89.
    EXPECT_GT(out_psnr, in_psnr + 4.0) << r.output;
    EXPECT_GT(out_ssim, in_ssim + 0.2) << r.output;
    // The same through the renderer's asynchronous engine (--denoise on): the rendered image is the
    // denoised one, with the same quality gain.
    const CommandResult on = run_himalaya("render " + size + "--spp 8 --seed 3 -q -o " + (dir / "on.exr").string());
    ASSERT_EQ(on.code, 0) << on.output;
    const CommandResult on_q = run_himalaya("denoise --color " + (dir / "on.exr").string() + " --ref " +
                                            (dir / "ref.exr").string() + " -o " + (dir / "unused.exr").string());
    ASSERT_EQ(on_q.code, 0) << on_q.output;
    EXPECT_GT(psnr_from(on_q.output, "input"), in_psnr + 4.0) << on_q.output;
    // --maxerror turns the comparison into a pass/fail check.
    const CommandResult strict =
        run_himalaya("denoise --color " + aov + "/color.pfm --ref " + (dir / "ref.exr").string() +
                     " --maxerror 0.0000001 -o " + (dir / "strict.exr").string());
    EXPECT_EQ(strict.code, 4) << strict.output;  // threshold exceeded, not "internal error"
    EXPECT_NE(strict.output.find("exceeds --maxerror"), std::string::npos) << strict.output;
    EXPECT_EQ(strict.output.find("internal"), std::string::npos) << strict.output;
    EXPECT_FALSE(fs::exists(dir / "strict.exr")) << "a failed --maxerror check must write nothing";
    // A threshold that could never fail is refused, not silently skipped (issue 14).
    for (const char* bad : {"nan", "-1", "inf"}) {
        expect_bad_input(run_himalaya("denoise --color " + aov + "/color.pfm --ref " + (dir / "ref.exr").string() +
                                      " --maxerror " + bad + " -o " + (dir / "never.exr").string()),
                         "--maxerror must be", dir / "never.exr");
    }
}

// README: exit code 3 when there is no usable device, e.g. --device names none.
TEST(Cli, NoUsableDeviceExitsWith3) {
    const CommandResult r =
        run_himalaya("render --device 99 --spp 1 --width 8 --height 8 -o " + (output_dir() / "nodevice.png").string());
    EXPECT_EQ(r.code, 3) << r.output;
    EXPECT_NE(r.output.find("99"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(output_dir() / "nodevice.png"));
}

TEST(Cli, DenoiseBadInputs) {
    const fs::path dir = output_dir();
    himalaya::base::HostImage a(8, 8, 3, 0.5f), b(4, 8, 3, 0.5f);
    ASSERT_TRUE(himalaya::io::write_image(dir / "a.exr", a));
    ASSERT_TRUE(himalaya::io::write_image(dir / "b.pfm", b));
    const std::string out = (dir / "o.exr").string();
    expect_bad_input(run_himalaya("denoise --color " + (dir / "a.exr").string() + " --albedo " +
                                  (dir / "b.pfm").string() + " -o " + out),
                     "is 4x8 but color is 8x8", out);
    expect_bad_input(run_himalaya("denoise --color " + (dir / "a.exr").string() + " --normal " +
                                  (dir / "a.exr").string() + " -o " + out),
                     "--albedo", out);
    expect_bad_input(run_himalaya("denoise --color " + (dir / "none.exr").string() + " -o " + out), "none.exr", out);
    // Thread counts no pool can start are refused before any work (oneDNN crashed at 65536).
    for (const char* denoiser : {"atrous", "unet"}) {
        expect_bad_input(run_himalaya("denoise --color " + (dir / "a.exr").string() + " --denoiser " + denoiser +
                                      " --threads 65536 -o " + out),
                         "worker threads", out);
    }
    expect_bad_input(run_himalaya("denoise --color " + (dir / "a.exr").string() + " --denoiser nope -o " + out), "nope",
                     out);
    std::ofstream(dir / "bad.tza") << "not a tza file at all";
    expect_bad_input(run_himalaya("denoise --color " + (dir / "a.exr").string() + " --denoiser unet --weights " +
                                  (dir / "bad.tza").string() + " -o " + out),
                     "bad.tza", out);
    expect_bad_input(run_himalaya("denoise --input " + (dir / "a.exr").string() + " --color " +
                                  (dir / "a.exr").string() + " -o " + out),
                     "either", out);
    expect_bad_input(run_himalaya("denoise --color " + (dir / "a.exr").string() + " -o " + (dir / "o.tif").string()),
                     ".exr, .pfm or .png", dir / "o.tif");
    // NaN/Inf pixels are sanitized, never propagated.
    himalaya::base::HostImage nan(8, 8, 3, 0.5f);
    nan.at(3, 3, 0) = std::nanf("");
    nan.at(4, 4, 1) = INFINITY;
    ASSERT_TRUE(himalaya::io::write_image(dir / "nan.exr", nan));
    const CommandResult r = run_himalaya("denoise --color " + (dir / "nan.exr").string() + " -o " + out);
    ASSERT_EQ(r.code, 0) << r.output;
    auto den = himalaya::io::read_image(out);
    ASSERT_TRUE(den);
    for (float v : den->pixels) EXPECT_TRUE(std::isfinite(v));
}

TEST(Cli, BenchPrintsNumbers) {
    const CommandResult t = run_himalaya("bench tonemap --width 64 --height 64 --iterations 3");
    ASSERT_EQ(t.code, 0) << t.output;
    EXPECT_NE(t.output.find("copy bandwidth"), std::string::npos);
    EXPECT_NE(t.output.find("R32G32B32A32_SFLOAT"), std::string::npos);
    const CommandResult all = run_himalaya("bench tonemap --width 64 --height 64 --iterations 3 --tonemap all");
    ASSERT_EQ(all.code, 0) << all.output;
    for (const auto op : himalaya::passes::kTonemapOperators) {
        EXPECT_NE(all.output.find(std::string(" ") + himalaya::passes::tonemap_operator_name(op) + " "),
                  std::string::npos)
            << all.output;
    }
    EXPECT_NE(all.output.find(" lut "), std::string::npos) << all.output;
    expect_bad_input(run_himalaya("bench tonemap --tonemap bogus"), "or all");
    const CommandResult f = run_himalaya("bench frame --width 32 --height 32 --frames 2");
    ASSERT_EQ(f.code, 0) << f.output;
    EXPECT_NE(f.output.find("spp/s"), std::string::npos);
    const CommandResult d = run_himalaya("bench denoise --width 32 --height 32 --denoiser atrous");
    ASSERT_EQ(d.code, 0) << d.output;
    EXPECT_NE(d.output.find("atrous"), std::string::npos);
    // --per-pass on the CPU unet: the transforms, the step kinds and every conv with its GFLOP/s.
    // In the blocked layout (HIMALAYA_UNET_LAYOUT, any ISA) OIDN's concats run in place.
    CommandResult u;
    u.code = run_command("HIMALAYA_UNET_LAYOUT=blocked " + himalaya_binary().string() +
                             " bench denoise --width 48 --height 32 --denoise-device cpu --denoiser unet "
                             "--synthetic-weights unet_small --per-pass --threads 2",
                         &u.output);
    ASSERT_EQ(u.code, 0) << u.output;
    EXPECT_NE(u.output.find("unet cpu steps 48x32, 2 threads, 1 tile(s)"), std::string::npos) << u.output;
    for (const char* line :
         {"  input ", "  conv ", "  pool ", "  upsample ", "  output ", "    enc_conv0 ", "    dec_conv0 "})
        EXPECT_NE(u.output.find(line), std::string::npos) << line << "\n" << u.output;
    EXPECT_EQ(u.output.find("  concat "), std::string::npos) << u.output;
}

TEST(Cli, RenderWithAnEnvironmentMapAndBrokenMaps) {
    const fs::path dir = output_dir();
    // A 32x16 map: bright sky above the horizon, dark ground below; a Radiance .hdr copy.
    himalaya::base::HostImage map(32, 16, 3);
    for (uint32_t y = 0; y < 16; ++y) {
        for (uint32_t x = 0; x < 32; ++x) {
            for (uint32_t c = 0; c < 3; ++c) map.at(x, y, c) = y < 8 ? 2.0f + 0.1f * float(c) : 0.05f;
        }
    }
    ASSERT_TRUE(himalaya::io::write_image(dir / "sky.exr", map));
    const CommandResult ok = run_himalaya("render --scene furnace --env " + (dir / "sky.exr").string() +
                                          " --env-rotation 45 --env-intensity 0.5 --spp 4 --denoise off --width 32 "
                                          "--height 32 -o " +
                                          (dir / "env.exr").string());
    ASSERT_EQ(ok.code, 0) << ok.output;
    auto img = himalaya::io::read_image(dir / "env.exr");
    ASSERT_TRUE(img) << img.error().message;
    // The corner shows the sky seen just above the horizon (the camera looks along -z at y = 0):
    // 0.5 × the map's bilinear blend of sky and ground rows there — between the two, not black.
    EXPECT_GT(img->at(0, 0, 0), 0.05f * 0.5f);
    EXPECT_LT(img->at(0, 0, 0), 2.0f * 0.5f + 1e-3f);

    // Broken maps: each one line naming the file and what is wrong, nothing written.
    const std::string tail = " --spp 1 --denoise off --width 8 --height 8 -o " + (dir / "x.png").string();
    expect_bad_input(run_himalaya("render --env " + (dir / "none.exr").string() + tail), "none.exr", dir / "x.png");
    {
        std::ifstream in(dir / "sky.exr", std::ios::binary);
        std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        std::ofstream(dir / "truncated.exr", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
    }
    expect_bad_input(run_himalaya("render --env " + (dir / "truncated.exr").string() + tail), "truncated.exr",
                     dir / "x.png");
    himalaya::base::HostImage square(16, 16, 3);
    ASSERT_TRUE(himalaya::io::write_image(dir / "square.exr", square));
    expect_bad_input(run_himalaya("render --env " + (dir / "square.exr").string() + tail), "twice as wide",
                     dir / "x.png");
    himalaya::base::HostImage nan_map = map;
    nan_map.at(3, 2, 1) = std::numeric_limits<float>::quiet_NaN();
    ASSERT_TRUE(himalaya::io::write_image(dir / "nan.exr", nan_map));
    expect_bad_input(run_himalaya("render --env " + (dir / "nan.exr").string() + tail), "texel (3, 2) is NaN",
                     dir / "x.png");
    std::ofstream(dir / "bad.hdr") << "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 16 +X 32\n";
    expect_bad_input(run_himalaya("render --env " + (dir / "bad.hdr").string() + tail), "truncated", dir / "x.png");
    expect_bad_input(run_himalaya("render --env-intensity 2" + tail), "need --env", dir / "x.png");
    expect_bad_input(run_himalaya("render --env " + (dir / "sky.exr").string() + " --env-intensity -1" + tail),
                     "--env-intensity", dir / "x.png");
}

// --scene random:SEED (docs/random-scenes.md): the same seed gives the same image bit for bit, two
// seeds give different scenes and images.
TEST(Cli, RandomSceneIsDeterministicPerSeed) {
    const fs::path dir = output_dir();
    auto render = [&](const std::string& scene, const std::string& file) {
        const CommandResult r = run_himalaya(
            "render --scene " + scene + " --width 40 --height 30 --spp 2 --denoise off -q -o " + (dir / file).string());
        EXPECT_EQ(r.code, 0) << r.output;
        auto img = himalaya::io::read_image(dir / file);
        EXPECT_TRUE(img) << file;
        return img ? img->pixels : std::vector<float>{};
    };
    const std::vector<float> a = render("random:3", "a.exr");
    const std::vector<float> b = render("random:3", "b.exr");
    const std::vector<float> c = render("random:4", "c.exr");
    ASSERT_FALSE(a.empty());
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(float))) << "random:3 rendered twice differs";
    ASSERT_EQ(a.size(), c.size());
    EXPECT_NE(0, std::memcmp(a.data(), c.data(), a.size() * sizeof(float))) << "random:3 and random:4 look alike";
    const CommandResult da = run_himalaya("render --scene random:3 --describe");
    const CommandResult dc = run_himalaya("render --scene random:4 --describe");
    ASSERT_EQ(da.code, 0) << da.output;
    ASSERT_EQ(dc.code, 0) << dc.output;
    EXPECT_NE(da.output, dc.output);
}

// Lighting is normalised per seed: at EV 0 after ACES no image is black or blown out.
TEST(Cli, RandomScenesAreNeitherBlackNorBlownOut) {
    const fs::path dir = output_dir();
    for (const char* seed : {"1", "2", "5", "8"}) {
        const fs::path png = dir / (std::string("random") + seed + ".png");
        const CommandResult r = run_himalaya("render --scene random:" + std::string(seed) +
                                             " --width 64 --height 64 --spp 8 -q -o " + png.string());
        ASSERT_EQ(r.code, 0) << r.output;
        auto img = himalaya::io::read_image(png);
        ASSERT_TRUE(img);
        double sum = 0.0;
        size_t white = 0, black = 0;
        for (size_t p = 0; p < img->pixel_count(); ++p) {
            double v = 0.0;
            for (uint32_t c = 0; c < 3; ++c) v += img->pixels[p * img->channels + c] / 3.0;
            sum += v;
            white += v > 0.98 ? 1 : 0;
            black += v < 0.02 ? 1 : 0;
        }
        const double mean = sum / double(img->pixel_count());
        EXPECT_GT(mean, 0.12) << "random:" << seed << " is too dark: " << png;
        EXPECT_LT(mean, 0.8) << "random:" << seed << " is blown out: " << png;
        EXPECT_LT(double(white) / double(img->pixel_count()), 0.25) << "random:" << seed << ": " << png;
        EXPECT_LT(double(black) / double(img->pixel_count()), 0.25) << "random:" << seed << ": " << png;
    }
}

TEST(Cli, RandomSceneDescribe) {
    const fs::path dir = output_dir();
    const CommandResult r = run_himalaya("render --scene random:11 --describe -o " + (dir / "no.png").string());
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_FALSE(fs::exists(dir / "no.png"));  // nothing rendered
    for (const char* line :
         {"scene random:11", "layout: ", "object 1: ", "environment: ", "sun: ", "camera: ", "lighting: "}) {
        EXPECT_NE(r.output.find(line), std::string::npos) << line << " missing in:\n" << r.output;
    }
    // The same text from view and bench frame, with --env noted.
    const CommandResult bench = run_himalaya("bench frame --scene random:11 --describe");
    ASSERT_EQ(bench.code, 0) << bench.output;
    EXPECT_EQ(bench.output, r.output);
    const CommandResult view = run_himalaya("view --scene random:11 --describe --env x.exr");
    ASSERT_EQ(view.code, 0) << view.output;
    EXPECT_EQ(view.output.rfind(r.output, 0), 0u) << view.output;
    EXPECT_NE(view.output.find("environment override: --env x.exr"), std::string::npos) << view.output;
    expect_bad_input(run_himalaya("render --scene cornell --describe"), "needs --scene random:SEED");
}

TEST(Cli, RandomSceneBadSeeds) {
    const fs::path dir = output_dir();
    for (const char* bad : {"random:", "random:abc", "random:-1", "random:99999999999999999999"}) {
        const CommandResult r =
            run_himalaya(std::string("render --scene ") + bad + " -o " + (dir / "bad.png").string());
        expect_bad_input(r, "random:SEED", dir / "bad.png");
        EXPECT_EQ(r.code, 2) << r.output;
        EXPECT_NE(last_line(r.output).find(std::string("'") + bad + "'"), std::string::npos) << r.output;
        const CommandResult d = run_himalaya(std::string("render --describe --scene ") + bad);
        EXPECT_EQ(d.code, 2) << d.output;
    }
    const CommandResult b = run_himalaya("bench frame --scene random:x --width 8 --height 8 --frames 1");
    expect_bad_input(b, "random:SEED");
}

TEST(Cli, BenchFrameOnARandomScene) {
    const CommandResult f = run_himalaya("bench frame --scene random:3 --width 32 --height 32 --frames 2");
    ASSERT_EQ(f.code, 0) << f.output;
    EXPECT_NE(f.output.find("path tracing 32x32 (random:3)"), std::string::npos) << f.output;
    EXPECT_NE(f.output.find("spp/s"), std::string::npos) << f.output;
    EXPECT_NE(f.output.find("Msamples/s"), std::string::npos) << f.output;
}
