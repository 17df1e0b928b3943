// The path tracer on lavapipe: energy (white furnace), determinism, auxiliary accumulation.
#include "passes/path_tracer_fixture.h"

#include <cmath>

using namespace himalaya;
using base::HostImage;
using himalaya::test::ReferenceViewTest;

TEST_F(ReferenceViewTest, WhiteFurnaceConservesEnergy) {
    const scene::Scene scene = scene::make_furnace_scene();
    base::HostImage beauty;
    const uint32_t w = 64, h = 64;
    trace(scene, w, h, 16, 0, &beauty);
    // Sphere of radius 1 at distance 4 with a 40° vertical field of view: angular radius
    // asin(1/4) = 14.48°, i.e. 0.7 of the half-height. Check well inside and well outside it.
    int sphere = 0, background = 0;
    const float tan_half = std::tan(20.0f * 3.14159265f / 180.0f);
    const float edge = std::tan(std::asin(0.25f)) / tan_half;  // in NDC units
    for (uint32_t y = 0; y < h; ++y) {
        for (uint32_t x = 0; x < w; ++x) {
            const float nx = (float(x) + 0.5f) / float(w) * 2.0f - 1.0f,
                        ny = (float(y) + 0.5f) / float(h) * 2.0f - 1.0f;
            const float r = std::sqrt(nx * nx + ny * ny);
            for (int c = 0; c < 3; ++c) {
                const float v = beauty.at(x, y, c);
                if (r < edge * 0.85f) {
                    EXPECT_NEAR(v, 0.5f, 0.5f * 0.005f) << x << "," << y;
                    ++sphere;
                } else if (r > edge * 1.15f) {
                    EXPECT_FLOAT_EQ(v, 1.0f) << x << "," << y;
                    ++background;
                }
            }
        }
    }
    EXPECT_GT(sphere, 300);
    EXPECT_GT(background, 3000);
}

TEST_F(ReferenceViewTest, DeterministicForSameSeedAndDifferentForOther) {
    const scene::Scene scene = scene::make_cornell_box_scene();
    base::HostImage a, b, c;
    trace(scene, 32, 32, 3, 5, &a);
    trace(scene, 32, 32, 3, 5, &b);
    trace(scene, 32, 32, 3, 6, &c);
    EXPECT_EQ(a.pixels, b.pixels);
    EXPECT_NE(a.pixels, c.pixels);
}

TEST_F(ReferenceViewTest, AuxiliariesAreAccumulatedAndCornellLooksRight) {
    const scene::Scene scene = scene::make_cornell_box_scene();
    base::HostImage beauty, albedo, normal;
    const uint32_t w = 48, h = 48;
    trace(scene, w, h, 8, 0, &beauty, &albedo, &normal);
    // Left wall red, right wall green (the classic orientation), in albedo and in radiance.
    const uint32_t y = h / 2;
    EXPECT_GT(albedo.at(2, y, 0), 0.5f);
    EXPECT_LT(albedo.at(2, y, 1), 0.2f);
    EXPECT_GT(albedo.at(w - 3, y, 1), 0.3f);
    EXPECT_LT(albedo.at(w - 3, y, 0), 0.3f);
    EXPECT_GT(beauty.at(2, y, 0), beauty.at(2, y, 1));
    EXPECT_GT(beauty.at(w - 3, y, 1), beauty.at(w - 3, y, 0));
    // Accumulated (anti-aliased) auxiliaries: pixels straddling an edge hold an albedo between two
    // materials' values, which a last-sample albedo never has.
    int mixed = 0;
    for (size_t i = 0; i < albedo.pixel_count(); ++i) {
        float nearest = 1e9f;
        for (const auto& m : scene.materials) {
            float d = 0.0f;
            for (int c = 0; c < 3; ++c) d = std::max(d, std::fabs(albedo.pixels[i * 4 + c] - m.base_color[c]));
            nearest = std::min(nearest, d);
        }
        if (nearest > 0.05f) ++mixed;
    }
    EXPECT_GT(mixed, 10);
    for (size_t i = 0; i < normal.pixel_count(); ++i) {
        const float len = std::sqrt(normal.pixels[i * 4] * normal.pixels[i * 4] +
                                    normal.pixels[i * 4 + 1] * normal.pixels[i * 4 + 1] +
                                    normal.pixels[i * 4 + 2] * normal.pixels[i * 4 + 2]);
        EXPECT_LE(len, 1.01f);
    }
    for (float v : beauty.pixels) EXPECT_TRUE(std::isfinite(v));
}
