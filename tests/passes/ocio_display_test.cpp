// OpenColorIO display transforms baked into the TonemappingPass's LUT, on lavapipe, against
// OpenColorIO's own CPU processor on Blender's config (Debian blender-data): within 2 LSB (8-bit)
// for Filmic, Standard, Filmic Log and a Filmic look; the names and configs it refuses.
#include <himalaya/graph/frame_resources.h>
#include <himalaya/graph/gpu_transfer.h>
#include <himalaya/passes/offscreen_tonemap.h>
#include <himalaya/passes/tonemap_operators.h>
#include <himalaya/passes/tonemapping_pass.h>

#include "support/gpu_fixture.h"

#ifdef HIMALAYA_HAS_OCIO
#include <himalaya/passes/ocio_display.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <random>

using namespace himalaya;
using base::HostImage;

namespace {

// Blender's config as Debian's blender-data installs it (scripts/setup installs the package).
const char* const kBlenderConfig = "/usr/share/blender/datafiles/colormanagement/config.ocio";

HostImage hdr_test_image() {
    const float inf = std::numeric_limits<float>::infinity();
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const std::vector<float> special = {0.0f, 1e-6f, 1e-3f, 0.18f, 0.5f, 1.0f, 2.0f, 10.0f, 1e4f, inf, nan, -1.0f};
    HostImage img(48, 24, 4, 1.0f);
    std::mt19937 rng(17);
    std::lognormal_distribution<float> hdr(-1.5f, 2.5f);
    std::uniform_real_distribution<float> tint(0.2f, 1.0f);
    for (uint32_t y = 0; y < img.height; ++y) {
        for (uint32_t x = 0; x < img.width; ++x) {
            const float base = hdr(rng);
            for (uint32_t c = 0; c < 3; ++c) {
                const size_t i = size_t(y) * img.width + x;
                img.at(x, y, c) = y < 2 ? special[(i + size_t(c) * 5) % special.size()] : base * tint(rng);
            }
        }
    }
    return img;
}

// The pass's input rules (NaN, negatives -> 0; +Inf -> 65504) and exposure, then OCIO's CPU processor.
std::vector<uint8_t> ocio_reference(const passes::OcioDisplaySettings& settings, const HostImage& src, float exposure) {
    std::vector<float> rgb(src.pixel_count() * 3);
    for (size_t i = 0; i < src.pixel_count(); ++i) {
        for (int c = 0; c < 3; ++c) {
            const double v = passes::tonemap_sanitize_reference(
                passes::tonemap_sanitize_reference(src.pixels[i * 4 + c], INFINITY) * exposure, 65504.0);
            rgb[i * 3 + c] = float(v);
        }
    }
    auto out = passes::apply_ocio_display_cpu(settings, rgb);
    EXPECT_TRUE(out) << out.error().message;
    std::vector<uint8_t> codes(rgb.size());
    for (size_t i = 0; out && i < codes.size(); ++i) {
        codes[i] = uint8_t(std::lround(std::clamp(double((*out)[i]), 0.0, 1.0) * 255.0));
    }
    return codes;
}

}  // namespace

class OcioDisplayTest : public test::GpuTest {
protected:
    void SetUp() override {
        ASSERT_TRUE(std::filesystem::exists(kBlenderConfig))
            << kBlenderConfig << " missing: scripts/setup installs blender-data";
        test::GpuTest::SetUp();
    }

    std::vector<uint8_t> run(const HostImage& src, const passes::TonemapSettings& settings, passes::TonemapPath path,
                             float exposure) {
        auto resources = graph::FrameResources::create(ctx());
        EXPECT_TRUE(resources);
        const VkFormat format =
            path == passes::TonemapPath::kCompute ? VK_FORMAT_R8G8B8A8_UNORM : VK_FORMAT_R8G8B8A8_SRGB;
        auto pass = passes::TonemappingPass::create(ctx(), **resources, format, path, settings);
        EXPECT_TRUE(pass) << pass.error().message;
        if (!pass) return {};
        graph::ResourceState state;
        auto gpu =
            graph::upload_image(ctx(), src, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_USAGE_SAMPLED_BIT, state, "src");
        EXPECT_TRUE(gpu);
        auto out =
            passes::tonemap_offscreen(ctx(), **resources, **pass,
                                      {gpu->handle(), gpu->view(), gpu->format(), gpu->extent()}, state, {exposure, 0});
        EXPECT_TRUE(out) << out.error().message;
        return out ? *out : std::vector<uint8_t>{};
    }
};

TEST_F(OcioDisplayTest, BakedLutMatchesOpenColorIoCpuProcessorWithin2Lsb) {
    const HostImage src = hdr_test_image();
    struct Case {
        std::string view, look;
    };
    const Case cases[] = {{"Filmic", ""}, {"Standard", ""}, {"Filmic Log", ""}, {"Filmic", "Medium High Contrast"}};
    for (const Case& c : cases) {
        passes::OcioDisplaySettings o{kBlenderConfig, "sRGB", c.view, c.look, 65};
        auto lut = passes::bake_ocio_display(o);
        ASSERT_TRUE(lut) << lut.error().message;
        passes::TonemapSettings s;
        s.op = passes::TonemapOperator::kLut;
        s.lut = std::make_shared<const passes::DisplayLut>(std::move(*lut));
        for (const float ev : {0.0f, 2.0f}) {
            const float exposure = std::exp2(ev);
            const std::vector<uint8_t> want = ocio_reference(o, src, exposure);
            for (const passes::TonemapPath path : {passes::TonemapPath::kCompute, passes::TonemapPath::kGraphics}) {
                const std::vector<uint8_t> got = run(src, s, path, exposure);
                ASSERT_EQ(got.size(), src.pixel_count() * 4);
                int worst = 0, worst_lut = 0;
                for (size_t i = 0; i < src.pixel_count(); ++i) {
                    const passes::Rgb lut_ref = passes::tonemap_reference(
                        {src.pixels[i * 4], src.pixels[i * 4 + 1], src.pixels[i * 4 + 2]}, exposure, s);
                    const double l[3] = {lut_ref.r, lut_ref.g, lut_ref.b};
                    for (int ch = 0; ch < 3; ++ch) {
                        const int d = std::abs(int(got[i * 4 + ch]) - int(want[i * 3 + ch]));
                        worst = std::max(worst, d);
                        ASSERT_LE(d, 2) << c.view << " " << c.look << " ev " << ev << " pixel " << i << " ch " << ch
                                        << " input " << src.pixels[i * 4 + ch] << " got " << int(got[i * 4 + ch])
                                        << " OCIO " << int(want[i * 3 + ch]);
                        worst_lut =
                            std::max(worst_lut, std::abs(int(got[i * 4 + ch]) - int(passes::srgb8_reference(l[ch]))));
                    }
                }
                EXPECT_LE(worst_lut, 1) << "GPU vs the CPU LUT reference, " << c.view;
                RecordProperty(c.view + c.look + "_worst", worst);
            }
        }
    }
}

TEST_F(OcioDisplayTest, BadNamesAndConfigsAreRefusedListingTheValidNames) {
    auto d = passes::check_ocio_display({kBlenderConfig, "Cinema", "", "", 65});
    ASSERT_FALSE(d);
    EXPECT_EQ(d.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(d.error().message.find("valid: sRGB, XYZ, None"), std::string::npos) << d.error().message;
    auto v = passes::check_ocio_display({kBlenderConfig, "sRGB", "AgX", "", 65});
    ASSERT_FALSE(v);
    EXPECT_NE(v.error().message.find("Standard, Filmic, Filmic Log, Raw, False Color"), std::string::npos)
        << v.error().message;
    auto l = passes::check_ocio_display({kBlenderConfig, "sRGB", "Filmic", "Punchy", 65});
    ASSERT_FALSE(l);
    EXPECT_NE(l.error().message.find("Medium High Contrast"), std::string::npos) << l.error().message;
    auto c = passes::check_ocio_display({"/nonexistent/config.ocio", "", "", "", 65});
    ASSERT_FALSE(c);
    EXPECT_NE(c.error().message.find("/nonexistent/config.ocio"), std::string::npos);
    EXPECT_EQ(c.error().message.find('\n'), std::string::npos);
    EXPECT_FALSE(passes::bake_ocio_display({kBlenderConfig, "", "", "", 1}));
    // No config and no $OCIO; then $OCIO names it (defaults: the config's display and view).
    const char* saved = std::getenv("OCIO");
    const std::string saved_value = saved ? saved : "";
    unsetenv("OCIO");
    auto none = passes::check_ocio_display({});
    ASSERT_FALSE(none);
    EXPECT_NE(none.error().message.find("$OCIO"), std::string::npos);
    setenv("OCIO", kBlenderConfig, 1);
    auto lut = passes::bake_ocio_display({"", "", "", "", 9});
    if (saved) {
        setenv("OCIO", saved_value.c_str(), 1);
    } else {
        unsetenv("OCIO");
    }
    ASSERT_TRUE(lut) << lut.error().message;
    EXPECT_NE(lut->description.find("sRGB / Standard"), std::string::npos) << lut->description;  // the defaults
    EXPECT_EQ(lut->rgb.size(), 9u * 9u * 9u * 3u);
}

#else
TEST(OcioDisplay, NotBuilt) {
    GTEST_SKIP() << "this build has no OpenColorIO (libopencolorio-dev missing)";
}
#endif
