#pragma once
// Bounding volume hierarchy over triangles: a binned SAH builder on the CPU and a CPU traversal
// that mirrors the GLSL one in shaders/common/scene.glsl (same node layout, same box and triangle
// tests, so the tests on the CPU speak for the GPU path tracer too).
//
// Thread safety: a built Bvh is immutable; any number of threads may call intersect/occluded.
#include <himalaya/base/result.h>

#include <glm/glm.hpp>

#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <vector>

namespace himalaya::scene {

// Axis-aligned box. A default-constructed box is empty (min = +inf, max = -inf).
struct Aabb {
    glm::vec3 min{std::numeric_limits<float>::infinity()};
    glm::vec3 max{-std::numeric_limits<float>::infinity()};

    void extend(const glm::vec3& p) {
        min = glm::min(min, p);
        max = glm::max(max, p);
    }
    void extend(const Aabb& b) {
        min = glm::min(min, b.min);
        max = glm::max(max, b.max);
    }
    [[nodiscard]] bool empty() const { return min.x > max.x || min.y > max.y || min.z > max.z; }
    [[nodiscard]] glm::vec3 center() const { return 0.5f * (min + max); }
    [[nodiscard]] glm::vec3 extent() const { return empty() ? glm::vec3(0.0f) : max - min; }
    // Half the surface area (all SAH needs); 0 for an empty box.
    [[nodiscard]] float half_area() const {
        const glm::vec3 e = extent();
        return e.x * e.y + e.y * e.z + e.z * e.x;
    }
    [[nodiscard]] bool contains(const glm::vec3& p) const {
        return glm::all(glm::greaterThanEqual(p, min)) && glm::all(glm::lessThanEqual(p, max));
    }
};

struct Triangle {
    glm::vec3 v0{0.0f};
    glm::vec3 v1{0.0f};
    glm::vec3 v2{0.0f};
};

// A ray; hits count only for t in the open interval (t_min, t_max). `direction` need not be unit
// length: t is in units of its length.
struct Ray {
    glm::vec3 origin{0.0f};
    glm::vec3 direction{0.0f, 0.0f, 1.0f};
    float t_min = 0.0f;
    float t_max = std::numeric_limits<float>::infinity();
};

// Where a ray meets a triangle: position = (1 - u - v) v0 + u v1 + v v2 = origin + t direction.
struct TriangleHit {
    float t = 0.0f;
    float u = 0.0f;
    float v = 0.0f;
};

// Closest hit of a BVH query; `triangle` indexes the span the BVH was built from.
struct BvhHit {
    float t = 0.0f;
    float u = 0.0f;
    float v = 0.0f;
    uint32_t triangle = 0;
};

// The one ray/triangle test of the project (Möller-Trumbore, two-sided, edges computed as
// v1 - v0 and v2 - v0 exactly like the GPU layout stores them). GLSL twin: scene_intersect_triangle.
[[nodiscard]] std::optional<TriangleHit> intersect_triangle(const Ray& ray, const Triangle& triangle);

// One node of the flattened depth-first tree. The root is node 0; an interior node's left child
// is the next node (index + 1) and `first` is its right child; a leaf (count > 0) covers
// triangles [first, first + count) of Bvh::triangles().
struct BvhNode {
    Aabb bounds;
    uint32_t first = 0;
    uint32_t count = 0;

    [[nodiscard]] bool is_leaf() const { return count > 0; }
};

// The builder never makes a tree deeper than this (root = depth 1), so a traversal stack of
// kBvhMaxDepth entries never overflows. GLSL twin: SCENE_BVH_STACK_SIZE.
inline constexpr uint32_t kBvhMaxDepth = 64;

struct BvhBuildOptions {
    uint32_t bin_count = 32;      // SAH bins per axis, 2..256
    uint32_t max_leaf_size = 4;   // leaves never hold more triangles, 1..16
    float traversal_cost = 1.0f;  // SAH cost of visiting a node, relative to one triangle test
};

class Bvh {
public:
    Bvh() = default;

    // Builds over `triangles` (copied, then reordered to leaf order). Deterministic: the same
    // input and options give the same tree. Fails with kInvalidArgument on a non-finite vertex or
    // bad options. An empty input gives an empty tree (no nodes) whose queries all miss.
    [[nodiscard]] static Result<Bvh> build(std::span<const Triangle> triangles, const BvhBuildOptions& options = {});

    // Closest hit in (ray.t_min, ray.t_max), or nothing.
    [[nodiscard]] std::optional<BvhHit> intersect(const Ray& ray) const;
    // True if anything is hit in (ray.t_min, ray.t_max) (shadow rays); stops at the first hit.
    [[nodiscard]] bool occluded(const Ray& ray) const;

    [[nodiscard]] const std::vector<BvhNode>& nodes() const { return nodes_; }
    // Triangles in leaf order; triangles()[i] is input triangle triangle_order()[i].
    [[nodiscard]] const std::vector<Triangle>& triangles() const { return triangles_; }
    [[nodiscard]] const std::vector<uint32_t>& triangle_order() const { return order_; }
    // Number of nodes on the longest root-to-leaf path (0 for an empty tree).
    [[nodiscard]] uint32_t depth() const { return depth_; }
    [[nodiscard]] Aabb bounds() const { return nodes_.empty() ? Aabb{} : nodes_[0].bounds; }

private:
    template <bool kAnyHit>
    std::optional<BvhHit> traverse(const Ray& ray) const;

    std::vector<BvhNode> nodes_;
    std::vector<Triangle> triangles_;
    std::vector<uint32_t> order_;
    uint32_t depth_ = 0;
};

}  // namespace himalaya::scene
