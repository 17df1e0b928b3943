// OIDN's tile-size rule and tile placement, and the choice of weights file from a folder.
#include <himalaya/base/host_image.h>
#include <himalaya/denoise/unet/unet_tiling.h>
#include <himalaya/denoise/unet/unet_weights.h>

#include "support/test_paths.h"

#include <gtest/gtest.h>

#include <fstream>

namespace himalaya::denoise {
using namespace himalaya::base;  // NOLINT(google-build-using-namespace): test code
namespace {

UnetTilePlan plan(uint32_t w, uint32_t h, uint32_t overlap) {
    UnetTileRules rules;
    rules.overlap = overlap;
    return plan_unet_tiles(w, h, rules);
}

// Every output pixel is written by exactly one tile, and every tile reads inside the image. Tiles
// form a grid, so checking the first row and column of tiles covers every pixel.
void expect_exact_cover(const UnetTilePlan& p, uint32_t w, uint32_t h) {
    ASSERT_EQ(p.tiles.size(), size_t(p.count_x) * p.count_y);
    for (const UnetTile& t : p.tiles) {
        EXPECT_EQ(t.in_x % 16, 0u);
        EXPECT_EQ(t.in_y % 16, 0u);
        EXPECT_EQ(t.tensor_x % 16, 0u);
        EXPECT_EQ(t.tensor_y % 16, 0u);
        EXPECT_LE(t.in_x + t.in_width, w);
        EXPECT_LE(t.in_y + t.in_height, h);
        EXPECT_LE(t.tensor_x + t.in_width, p.tile_width);
        EXPECT_LE(t.tensor_y + t.in_height, p.tile_height);
        EXPECT_GE(t.out_x, t.in_x);
        EXPECT_GE(t.out_y, t.in_y);
        EXPECT_LE(t.out_x + t.out_width, t.in_x + t.in_width);
        EXPECT_LE(t.out_y + t.out_height, t.in_y + t.in_height);
    }
    uint32_t x = 0;
    for (uint32_t j = 0; j < p.count_x; ++j) {
        EXPECT_EQ(p.tiles[j].out_x, x);
        x += p.tiles[j].out_width;
    }
    EXPECT_EQ(x, w);
    uint32_t y = 0;
    for (uint32_t i = 0; i < p.count_y; ++i) {
        EXPECT_EQ(p.tiles[size_t(i) * p.count_x].out_y, y);
        y += p.tiles[size_t(i) * p.count_x].out_height;
    }
    EXPECT_EQ(y, h);
}

TEST(UnetTiling, OidnTableWithTheDefaultCap) {
    struct Case {
        uint32_t w, h, overlap, tile_w, tile_h, count_x, count_y;
    };
    const Case cases[] = {
        {1920, 1080, 96, 1920, 1088, 1, 1},  {2560, 1440, 96, 2560, 1440, 1, 1},  {3840, 2160, 96, 2016, 2160, 2, 1},
        {3840, 2160, 112, 2032, 2160, 2, 1}, {4096, 4096, 96, 2144, 2144, 2, 2},  {4096, 4096, 112, 2160, 2160, 2, 2},
        {7680, 4320, 96, 2064, 2256, 4, 2},  {7680, 4320, 112, 2096, 1600, 4, 3}, {1920, 1080, 112, 1920, 1088, 1, 1},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(std::to_string(c.w) + "x" + std::to_string(c.h) + " overlap " + std::to_string(c.overlap));
        const UnetTilePlan p = plan(c.w, c.h, c.overlap);
        EXPECT_EQ(p.tile_width, c.tile_w);
        EXPECT_EQ(p.tile_height, c.tile_h);
        EXPECT_EQ(p.count_x, c.count_x);
        EXPECT_EQ(p.count_y, c.count_y);
        EXPECT_EQ(p.tiles.size(), size_t(c.count_x) * c.count_y);
        expect_exact_cover(p, c.w, c.h);
    }
}

TEST(UnetTiling, SingleTilePadsToSixteen) {
    const UnetTilePlan p = plan(37, 41, 96);
    ASSERT_EQ(p.tiles.size(), 1u);
    EXPECT_EQ(p.tile_width, 48u);
    EXPECT_EQ(p.tile_height, 48u);
    const UnetTile& t = p.tiles[0];
    EXPECT_EQ(t.tensor_x, 0u);
    EXPECT_EQ(t.tensor_y, 0u);
    EXPECT_EQ(t.out_width, 37u);
    EXPECT_EQ(t.out_height, 41u);
}

TEST(UnetTiling, MemoryBudgetShrinksTilesToTheMinimum) {
    UnetTileRules rules;
    rules.max_pixels = 0;
    rules.fits = [](uint32_t w, uint32_t h) { return uint64_t(w) * h <= 1000ull * 1000ull; };
    const UnetTilePlan p = plan_unet_tiles(1920, 1080, rules);
    EXPECT_LE(uint64_t(p.tile_width) * p.tile_height, 1000ull * 1000ull);
    EXPECT_GT(p.tiles.size(), 1u);
    expect_exact_cover(p, 1920, 1080);

    rules.fits = [](uint32_t, uint32_t) { return false; };  // never fits: stop at 768 x 768
    const UnetTilePlan smallest = plan_unet_tiles(1920, 1080, rules);
    EXPECT_EQ(smallest.tile_width, 768u);
    EXPECT_EQ(smallest.tile_height, 768u);
    expect_exact_cover(smallest, 1920, 1080);
}

TEST(UnetTiling, SmallMinimumTileCoversOddSizes) {
    UnetTileRules rules;
    rules.min_tile = 224;
    rules.max_pixels = 0;
    rules.fits = [](uint32_t, uint32_t) { return false; };
    const UnetTilePlan row = plan_unet_tiles(300, 45, rules);
    EXPECT_EQ(row.tile_width, 224u);
    EXPECT_EQ(row.tile_height, 48u);
    EXPECT_EQ(row.count_x, 4u);
    expect_exact_cover(row, 300, 45);
    for (uint32_t w : {193u, 250u, 401u, 999u}) {
        for (uint32_t h : {17u, 230u, 333u}) {
            SCOPED_TRACE(std::to_string(w) + "x" + std::to_string(h));
            expect_exact_cover(plan_unet_tiles(w, h, rules), w, h);
        }
    }
}

TEST(UnetWeights, ChoosesTheFileOidnWould) {
    struct Case {
        bool hdr, albedo, normal, clean;
        DenoiseQuality quality;
        std::vector<std::string> names;
    };
    using Q = DenoiseQuality;
    const Case cases[] = {
        {true, false, false, false, Q::kHigh, {"rt_hdr_large.tza", "rt_hdr.tza"}},
        {true, false, false, false, Q::kBalanced, {"rt_hdr.tza"}},
        {true, false, false, false, Q::kFast, {"rt_hdr_small.tza", "rt_hdr.tza"}},
        {true, true, false, true, Q::kBalanced, {"rt_hdr_alb.tza"}},  // clean_aux: only with both aux
        {true, true, true, false, Q::kHigh, {"rt_hdr_alb_nrm_large.tza", "rt_hdr_alb_nrm.tza"}},
        {true, true, true, false, Q::kFast, {"rt_hdr_alb_nrm_small.tza", "rt_hdr_alb_nrm.tza"}},
        // Clean aux falls back to the noisy-aux weights (Himalaya ships only those).
        {true,
         true,
         true,
         true,
         Q::kHigh,
         {"rt_hdr_calb_cnrm_large.tza", "rt_hdr_calb_cnrm.tza", "rt_hdr_alb_nrm_large.tza", "rt_hdr_alb_nrm.tza"}},
        {true, true, true, true, Q::kBalanced, {"rt_hdr_calb_cnrm.tza", "rt_hdr_alb_nrm.tza"}},
        {false,
         true,
         true,
         true,
         Q::kFast,
         {"rt_ldr_calb_cnrm_small.tza", "rt_ldr_calb_cnrm.tza", "rt_ldr_alb_nrm_small.tza", "rt_ldr_alb_nrm.tza"}},
        {false, false, false, false, Q::kBalanced, {"rt_ldr.tza"}},
    };
    for (const Case& c : cases) {
        UnetFeatures f{c.hdr, c.albedo, c.normal, c.clean};
        auto names = unet_weight_candidates(f, c.quality);
        ASSERT_TRUE(names);
        EXPECT_EQ(*names, c.names) << f.describe();
    }
    auto bad = unet_weight_candidates(UnetFeatures{true, false, true, false}, Q::kHigh);
    ASSERT_FALSE(bad);
    EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
}

TEST(UnetWeights, PicksFromAFolderOfOidnWeights) {
    // The files OIDN 2.3 ships for the RT filter's color inputs.
    const auto dir = test::output_dir();
    for (const char* name : {"rt_hdr", "rt_hdr_small", "rt_hdr_alb", "rt_hdr_alb_small", "rt_hdr_alb_nrm",
                             "rt_hdr_alb_nrm_small", "rt_hdr_calb_cnrm", "rt_hdr_calb_cnrm_small",
                             "rt_hdr_calb_cnrm_large", "rt_ldr", "rt_ldr_alb", "rt_ldr_alb_nrm", "rt_ldr_calb_cnrm"}) {
        std::ofstream(dir / (std::string(name) + ".tza")) << "x";
    }
    using Q = DenoiseQuality;
    auto pick = [&](UnetFeatures f, Q q) {
        auto path = find_unet_weights(dir, f, q);
        EXPECT_TRUE(path) << path.error().message;
        return path ? path->filename().string() : std::string();
    };
    const UnetFeatures noisy{true, true, true, false};
    const UnetFeatures clean{true, true, true, true};
    EXPECT_EQ(pick(noisy, Q::kHigh), "rt_hdr_alb_nrm.tza");
    EXPECT_EQ(pick(noisy, Q::kBalanced), "rt_hdr_alb_nrm.tza");
    EXPECT_EQ(pick(noisy, Q::kFast), "rt_hdr_alb_nrm_small.tza");
    EXPECT_EQ(pick(clean, Q::kHigh), "rt_hdr_calb_cnrm_large.tza");
    EXPECT_EQ(pick(clean, Q::kBalanced), "rt_hdr_calb_cnrm.tza");
    EXPECT_EQ(pick(clean, Q::kFast), "rt_hdr_calb_cnrm_small.tza");
    EXPECT_EQ(pick({true, false, false, false}, Q::kHigh), "rt_hdr.tza");
    EXPECT_EQ(pick({true, true, false, true}, Q::kFast), "rt_hdr_alb_small.tza");
    EXPECT_EQ(pick({false, true, true, true}, Q::kHigh), "rt_ldr_calb_cnrm.tza");
    EXPECT_EQ(pick({false, false, false, false}, Q::kFast), "rt_ldr.tza");  // no rt_ldr_small here
    // Without clean-aux files, clean aux takes the noisy-aux network.
    for (const char* name : {"rt_hdr_calb_cnrm", "rt_hdr_calb_cnrm_small", "rt_hdr_calb_cnrm_large"}) {
        std::filesystem::remove(dir / (std::string(name) + ".tza"));
    }
    EXPECT_EQ(pick(clean, Q::kHigh), "rt_hdr_alb_nrm.tza");
    EXPECT_EQ(pick(clean, Q::kFast), "rt_hdr_alb_nrm_small.tza");
}

TEST(UnetWeights, MissingFileNamesEverythingLookedFor) {
    const auto dir = test::output_dir();
    auto path = find_unet_weights(dir, UnetFeatures{true, true, true, true}, DenoiseQuality::kHigh);
    ASSERT_FALSE(path);
    EXPECT_EQ(path.error().code, ErrorCode::kNotFound);
    const std::string& m = path.error().message;
    EXPECT_NE(m.find(dir.string()), std::string::npos) << m;
    EXPECT_NE(m.find("rt_hdr_calb_cnrm_large.tza"), std::string::npos) << m;
    EXPECT_NE(m.find("rt_hdr_calb_cnrm.tza"), std::string::npos) << m;
    EXPECT_NE(m.find("albedo + normal (clean aux)"), std::string::npos) << m;
}

}  // namespace
}  // namespace himalaya::denoise
