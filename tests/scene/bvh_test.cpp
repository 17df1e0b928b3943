#include <himalaya/scene/builtin_scenes.h>
#include <himalaya/scene/bvh.h>

#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <random>
#include <vector>

using namespace himalaya::scene;
using namespace himalaya::base;  // NOLINT: test code

namespace {

std::optional<BvhHit> brute_force(const std::vector<Triangle>& triangles, Ray ray) {
    std::optional<BvhHit> best;
    for (uint32_t i = 0; i < triangles.size(); ++i) {
        if (auto hit = intersect_triangle(ray, triangles[i])) {
            ray.t_max = hit->t;
            best = BvhHit{hit->t, hit->u, hit->v, i};
        }
    }
    return best;
}

std::vector<Triangle> random_soup(uint32_t count, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> pos(-1.0f, 1.0f);
    std::uniform_real_distribution<float> size(-0.3f, 0.3f);
    std::vector<Triangle> soup;
    for (uint32_t i = 0; i < count; ++i) {
        const glm::vec3 c(pos(rng), pos(rng), pos(rng));
        soup.push_back(Triangle{c + glm::vec3(size(rng), size(rng), size(rng)),
                                c + glm::vec3(size(rng), size(rng), size(rng)),
                                c + glm::vec3(size(rng), size(rng), size(rng))});
    }
    return soup;
}

std::vector<Triangle> cornell_triangles() {
    const Scene scene = make_cornell_box_scene();
    std::vector<Triangle> triangles;
    for (const TriangleRef& ref : scene.traced_triangles()) triangles.push_back(scene.triangle(ref));
    return triangles;
}

glm::vec3 random_direction(std::mt19937& rng) {
    std::normal_distribution<float> n(0.0f, 1.0f);
    for (;;) {
        const glm::vec3 d(n(rng), n(rng), n(rng));
        if (glm::length(d) > 1e-3f) return glm::normalize(d);
    }
}

// Closest hits agree exactly (same triangle test); where the triangle differs, two triangles
// were hit at the same distance.
void expect_same(const std::optional<BvhHit>& bvh, const std::optional<BvhHit>& reference, int ray) {
    ASSERT_EQ(bvh.has_value(), reference.has_value()) << "ray " << ray;
    if (!bvh) return;
    EXPECT_EQ(bvh->t, reference->t) << "ray " << ray;
    if (bvh->triangle != reference->triangle) {
        EXPECT_NEAR(bvh->t, reference->t, 1e-6f * std::fabs(reference->t)) << "ray " << ray;
    }
}

void check_structure(const Bvh& bvh, const std::vector<Triangle>& input, uint32_t max_leaf) {
    const auto& nodes = bvh.nodes();
    const auto& tris = bvh.triangles();
    ASSERT_EQ(tris.size(), input.size());
    ASSERT_EQ(bvh.triangle_order().size(), input.size());
    std::vector<int> seen(input.size(), 0);
    for (size_t i = 0; i < tris.size(); ++i) {
        const uint32_t src = bvh.triangle_order()[i];
        ASSERT_LT(src, input.size());
        ++seen[src];
        EXPECT_EQ(tris[i].v0, input[src].v0);
    }
    for (int s : seen) EXPECT_EQ(s, 1);

    std::vector<int> covered(tris.size(), 0);
    // Walk the tree, checking containment and depth.
    struct Item {
        uint32_t node;
        uint32_t depth;
    };
    std::vector<Item> stack{{0, 1}};
    uint32_t max_depth = 0;
    size_t visited = 0;
    while (!stack.empty()) {
        const Item item = stack.back();
        stack.pop_back();
        ASSERT_LT(item.node, nodes.size());
        ++visited;
        max_depth = std::max(max_depth, item.depth);
        const BvhNode& n = nodes[item.node];
        if (n.is_leaf()) {
            EXPECT_LE(n.count, max_leaf);
            ASSERT_LE(size_t(n.first) + n.count, tris.size());
            for (uint32_t t = n.first; t < n.first + n.count; ++t) {
                ++covered[t];
                EXPECT_TRUE(n.bounds.contains(tris[t].v0) && n.bounds.contains(tris[t].v1) &&
                            n.bounds.contains(tris[t].v2))
                    << "node " << item.node << " triangle " << t;
            }
        } else {
            const uint32_t left = item.node + 1;
            const uint32_t right = n.first;
            ASSERT_LT(left, nodes.size());
            ASSERT_LT(right, nodes.size());
            EXPECT_GT(right, left);
            for (uint32_t child : {left, right}) {
                EXPECT_TRUE(n.bounds.contains(nodes[child].bounds.min) && n.bounds.contains(nodes[child].bounds.max))
                    << "node " << item.node << " child " << child;
                stack.push_back(Item{child, item.depth + 1});
            }
        }
    }
    EXPECT_EQ(visited, nodes.size());
    for (int c : covered) EXPECT_EQ(c, 1);
    EXPECT_EQ(max_depth, bvh.depth());
    EXPECT_LE(bvh.depth(), kBvhMaxDepth);
}

}  // namespace

TEST(Bvh, RandomSoupClosestHitMatchesBruteForce) {
    const auto soup = random_soup(1500, 7);
    auto bvh = Bvh::build(soup);
    ASSERT_TRUE(bvh) << bvh.error().message;
    check_structure(*bvh, soup, 4);
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> pos(-1.5f, 1.5f);
    int hits = 0;
    for (int i = 0; i < 3000; ++i) {
        Ray ray;
        ray.origin = glm::vec3(pos(rng), pos(rng), pos(rng));
        ray.direction = random_direction(rng) * (i % 3 == 0 ? 3.0f : 1.0f);  // non-unit too
        const auto reference = brute_force(soup, ray);
        expect_same(bvh->intersect(ray), reference, i);
        hits += reference.has_value();
        // Any-hit over a random segment agrees with "closest hit is inside the segment".
        Ray shadow = ray;
        shadow.t_max = std::uniform_real_distribution<float>(0.0f, 2.0f)(rng);
        EXPECT_EQ(bvh->occluded(shadow), brute_force(soup, shadow).has_value()) << "shadow ray " << i;
    }
    EXPECT_GT(hits, 1000);  // the test exercises hits, not only misses
}

TEST(Bvh, CornellBoxClosestHitMatchesBruteForce) {
    const auto tris = cornell_triangles();
    auto bvh = Bvh::build(tris);
    ASSERT_TRUE(bvh) << bvh.error().message;
    check_structure(*bvh, tris, 4);
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> x(1.0f, 550.0f), y(1.0f, 547.0f), z(1.0f, 558.0f);
    std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
    const Camera camera = make_cornell_box_scene().camera;
    int hits = 0;
    for (int i = 0; i < 4000; ++i) {
        Ray ray;
        if (i % 2 == 0) {  // from inside the box
            ray.origin = glm::vec3(x(rng), y(rng), z(rng));
            ray.direction = random_direction(rng);
        } else {  // primary rays
            ray.origin = camera.position;
            ray.direction = camera.ray_direction(glm::vec2(unit(rng), unit(rng)), 1.0f);
        }
        const auto reference = brute_force(tris, ray);
        expect_same(bvh->intersect(ray), reference, i);
        hits += reference.has_value();
        Ray shadow = ray;
        shadow.t_min = 0.01f;
        shadow.t_max = std::uniform_real_distribution<float>(1.0f, 900.0f)(rng);
        EXPECT_EQ(bvh->occluded(shadow), brute_force(tris, shadow).has_value()) << "shadow ray " << i;
    }
    EXPECT_GT(hits, 3000);
}

TEST(Bvh, AxisAlignedRaysHitFlatWalls) {
    const auto tris = cornell_triangles();
    auto bvh = Bvh::build(tris);
    ASSERT_TRUE(bvh);
    // Direction components exactly 0 against boxes of zero thickness (the floor, the back wall).
    Ray to_back{{500.0f, 400.0f, 100.0f}, {0.0f, 0.0f, 1.0f}};
    auto hit = bvh->intersect(to_back);
    ASSERT_TRUE(hit);
    EXPECT_NEAR(hit->t, 459.2f, 1e-3f);
    Ray to_floor{{100.0f, 100.0f, 400.0f}, {0.0f, -1.0f, 0.0f}};
    hit = bvh->intersect(to_floor);
    ASSERT_TRUE(hit);
    EXPECT_NEAR(hit->t, 100.0f, 1e-3f);
    Ray along_floor{{-10.0f, 0.0f, 500.0f}, {1.0f, 0.0f, 0.0f}};  // in the floor's plane
    expect_same(bvh->intersect(along_floor), brute_force(tris, along_floor), 0);
}

TEST(Bvh, BuildIsDeterministic) {
    const auto soup = random_soup(3000, 5);
    auto a = Bvh::build(soup);
    auto b = Bvh::build(soup);
    ASSERT_TRUE(a && b);
    ASSERT_EQ(a->nodes().size(), b->nodes().size());
    for (size_t i = 0; i < a->nodes().size(); ++i) {
        const BvhNode& x = a->nodes()[i];
        const BvhNode& y = b->nodes()[i];
        EXPECT_EQ(x.bounds.min, y.bounds.min);
        EXPECT_EQ(x.bounds.max, y.bounds.max);
        EXPECT_EQ(x.first, y.first);
        EXPECT_EQ(x.count, y.count);
    }
    EXPECT_EQ(a->triangle_order(), b->triangle_order());
    EXPECT_EQ(a->depth(), b->depth());
}

TEST(Bvh, SahBeatsNaiveTreeOnSoup) {
    // Leaves are small and the tree is reasonably balanced for uniform input.
    const auto soup = random_soup(4096, 9);
    auto bvh = Bvh::build(soup);
    ASSERT_TRUE(bvh);
    EXPECT_LE(bvh->depth(), 30u);
    size_t leaves = 0;
    for (const BvhNode& n : bvh->nodes()) leaves += n.is_leaf();
    EXPECT_GE(leaves, soup.size() / 4);
}

TEST(Bvh, DegenerateInputsStayWithinLimits) {
    // All centroids equal: SAH finds no split, median splits still give leaves of <= 4.
    std::vector<Triangle> same(100, Triangle{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}});
    auto bvh = Bvh::build(same);
    ASSERT_TRUE(bvh);
    check_structure(*bvh, same, 4);
    EXPECT_TRUE(bvh->intersect(Ray{{0.2f, 0.2f, -1.0f}, {0, 0, 1}}));

    // Exponentially spaced triangles with two bins make SAH peel one triangle per level (a chain
    // of 90 levels); the depth limit switches to median splits in time.
    std::vector<Triangle> chain;
    for (int i = 0; i < 90; ++i) {
        const float x = std::pow(2.5f, float(i));
        chain.push_back(Triangle{{x, 0, 0}, {x + 0.5f, 0, 0}, {x, 0.5f, 0}});
    }
    BvhBuildOptions two_bins;
    two_bins.bin_count = 2;
    bvh = Bvh::build(chain, two_bins);
    ASSERT_TRUE(bvh);
    check_structure(*bvh, chain, 4);
    EXPECT_GE(bvh->depth(), 50u);  // it did run towards the limit
    for (int i = 0; i < 8; ++i) {
        const float x = std::pow(2.5f, float(i));
        Ray ray{{x + 0.1f, 0.1f, -1.0f}, {0, 0, 1}};
        expect_same(bvh->intersect(ray), brute_force(chain, ray), i);
        EXPECT_TRUE(bvh->intersect(ray)) << i;
    }

    // Zero-area triangles are kept and never hit.
    std::vector<Triangle> flat(10, Triangle{{0, 0, 0}, {1, 1, 1}, {2, 2, 2}});
    bvh = Bvh::build(flat);
    ASSERT_TRUE(bvh);
    EXPECT_FALSE(bvh->intersect(Ray{{0.5f, 0.5f, -1.0f}, {0, 0, 1}}));
}

TEST(Bvh, EmptyAndInvalidInput) {
    auto empty = Bvh::build({});
    ASSERT_TRUE(empty);
    EXPECT_TRUE(empty->nodes().empty());
    EXPECT_EQ(empty->depth(), 0u);
    EXPECT_FALSE(empty->intersect(Ray{}));
    EXPECT_FALSE(empty->occluded(Ray{}));

    std::vector<Triangle> bad{Triangle{{0, 0, 0}, {1, 0, 0}, {0, std::nanf(""), 0}}};
    auto r = Bvh::build(bad);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, himalaya::ErrorCode::kInvalidArgument);
    EXPECT_NE(r.error().message.find("triangle 0"), std::string::npos);

    BvhBuildOptions options;
    options.bin_count = 1;
    EXPECT_FALSE(Bvh::build(random_soup(10, 1), options));
    options = {};
    options.max_leaf_size = 0;
    EXPECT_FALSE(Bvh::build(random_soup(10, 1), options));
}

TEST(Bvh, LeafSizeOptionIsHonoured) {
    const auto soup = random_soup(500, 2);
    BvhBuildOptions options;
    options.max_leaf_size = 1;
    options.bin_count = 16;
    auto bvh = Bvh::build(soup, options);
    ASSERT_TRUE(bvh);
    check_structure(*bvh, soup, 1);
}

TEST(Bvh, TriangleTestReportsBarycentrics) {
    const Triangle t{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    auto hit = intersect_triangle(Ray{{0.25f, 0.5f, 2.0f}, {0, 0, -2.0f}}, t);
    ASSERT_TRUE(hit);
    EXPECT_FLOAT_EQ(hit->t, 1.0f);  // direction length 2: t in units of it
    EXPECT_FLOAT_EQ(hit->u, 0.25f);
    EXPECT_FLOAT_EQ(hit->v, 0.5f);
    // Two-sided, and the (t_min, t_max) interval is open.
    EXPECT_TRUE(intersect_triangle(Ray{{0.25f, 0.25f, -1.0f}, {0, 0, 1}}, t));
    EXPECT_FALSE(intersect_triangle(Ray{{0.25f, 0.25f, -1.0f}, {0, 0, 1}, 0.0f, 1.0f}, t));
    EXPECT_FALSE(intersect_triangle(Ray{{0.25f, 0.25f, -1.0f}, {0, 0, 1}, 1.0f}, t));
    EXPECT_FALSE(intersect_triangle(Ray{{0.75f, 0.75f, -1.0f}, {0, 0, 1}}, t));
}
