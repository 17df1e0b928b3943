#include <himalaya/scene/bvh.h>

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <string>

namespace himalaya::scene {

namespace {

// Direction components smaller than this are replaced by it (keeping the sign) before taking the
// reciprocal, so slab distances never compute 0 * inf = NaN. GLSL twin: scene_safe_inverse.
constexpr float kTinyDirection = 1e-12f;
// Box exit distances are scaled by 1 + 2 gamma(3) (Ize, "Robust BVH Ray Traversal", 2013), so
// rounding in the slab test never culls a box that the triangle test would hit, flat boxes
// (axis-aligned walls) included. GLSL twin: SCENE_BOX_EXIT_SCALE.
constexpr float kBoxExitScale = 1.0000004f;

glm::vec3 safe_inverse(glm::vec3 d) {
    for (int c = 0; c < 3; ++c) {
        if (std::fabs(d[c]) < kTinyDirection) d[c] = std::copysign(kTinyDirection, d[c]);
    }
    return 1.0f / d;
}

// Slab test; on a hit `t_enter` is where the ray enters the box (clamped to t_min).
bool intersect_box(const Aabb& box, const glm::vec3& origin, const glm::vec3& inv_direction, float t_min, float t_max,
                   float& t_enter) {
    const glm::vec3 t0 = (box.min - origin) * inv_direction;
    const glm::vec3 t1 = (box.max - origin) * inv_direction;
    const glm::vec3 near = glm::min(t0, t1);
    const glm::vec3 far = glm::max(t0, t1);
    const float enter = std::max(std::max(near.x, near.y), std::max(near.z, t_min));
    const float exit = std::min(std::min(std::min(far.x, far.y), far.z) * kBoxExitScale, t_max);
    t_enter = enter;
    return enter <= exit;
}

// Number of tree levels (this node included) that median splits need to bring `count`
// triangles down to leaves of at most `leaf_size`.
uint32_t median_levels(uint32_t count, uint32_t leaf_size) {
    uint32_t levels = 1;
    while (count > leaf_size) {
        count = (count + 1) / 2;
        ++levels;
    }
    return levels;
}

struct BuildTask {
    uint32_t begin = 0;
    uint32_t end = 0;
    uint32_t parent = 0;  // node index of the parent (unused for the root)
    uint32_t depth = 1;   // root = 1
    bool is_right = false;
};

struct Bin {
    Aabb bounds;
    uint32_t count = 0;
};

struct Split {
    int axis = -1;     // -1: none found
    uint32_t bin = 0;  // left side = bins [0, bin)
    float cost = std::numeric_limits<float>::infinity();
    uint32_t left_count = 0;
};

class Builder {
public:
    Builder(std::span<const Triangle> triangles, const BvhBuildOptions& options)
        : order(triangles.size()), options_(options), prim_bounds_(triangles.size()), centroids_(triangles.size()) {
        for (size_t i = 0; i < triangles.size(); ++i) {
            Aabb b;
            b.extend(triangles[i].v0);
            b.extend(triangles[i].v1);
            b.extend(triangles[i].v2);
            prim_bounds_[i] = b;
            centroids_[i] = b.center();
            order[i] = uint32_t(i);
        }
    }

    void run() {
        if (order.empty()) return;
        nodes.reserve(2 * order.size() / std::max(1u, options_.max_leaf_size) + 1);
        std::vector<BuildTask> stack;
        stack.push_back(BuildTask{0, uint32_t(order.size()), 0, 1, false});
        while (!stack.empty()) {
            const BuildTask task = stack.back();
            stack.pop_back();
            const uint32_t index = uint32_t(nodes.size());
            nodes.emplace_back();
            if (task.is_right) nodes[task.parent].first = index;
            depth = std::max(depth, task.depth);

            Aabb bounds;
            Aabb centroid_bounds;
            for (uint32_t i = task.begin; i < task.end; ++i) {
                bounds.extend(prim_bounds_[order[i]]);
                centroid_bounds.extend(centroids_[order[i]]);
            }
            nodes[index].bounds = bounds;

            const uint32_t mid = choose_split(task, bounds, centroid_bounds);
            if (mid == task.begin) {  // leaf
                nodes[index].first = task.begin;
                nodes[index].count = task.end - task.begin;
                continue;
            }
            // Right first: the stack is LIFO, so the left child becomes node index + 1.
            stack.push_back(BuildTask{mid, task.end, index, task.depth + 1, true});
            stack.push_back(BuildTask{task.begin, mid, index, task.depth + 1, false});
        }
    }

    // Results of run(): nodes in depth-first order, leaf order of the triangles, tree depth.
    std::vector<BvhNode> nodes;
    std::vector<uint32_t> order;
    uint32_t depth = 0;

private:
    uint32_t bin_of(const glm::vec3& c, int axis, const Aabb& centroid_bounds, float scale) const {
        const float f = (c[axis] - centroid_bounds.min[axis]) * scale;
        const uint32_t last = options_.bin_count - 1;
        if (!(f > 0.0f)) return 0;
        return std::min(last, uint32_t(f));
    }

    // Partitions order[begin, end) and returns the first index of the right child, or
    // task.begin when the node should be a leaf.
    uint32_t choose_split(const BuildTask& task, const Aabb& bounds, const Aabb& centroid_bounds) {
        const uint32_t count = task.end - task.begin;
        if (count <= 1) return task.begin;
        const float area = bounds.half_area();
        const float leaf_cost = float(count) * area;
        const Split split = find_sah_split(task, centroid_bounds, area);

        const bool fits_depth =
            split.axis >= 0 &&
            task.depth + median_levels(std::max(split.left_count, count - split.left_count), options_.max_leaf_size) <=
                kBvhMaxDepth;
        if (count <= options_.max_leaf_size && !(fits_depth && split.cost < leaf_cost)) return task.begin;
        if (fits_depth) {
            const glm::vec3 extent = centroid_bounds.extent();
            const float scale = float(options_.bin_count) / extent[split.axis];
            auto* first = order.data() + task.begin;
            auto* last = order.data() + task.end;
            auto* middle = std::partition(first, last, [&](uint32_t prim) {
                return bin_of(centroids_[prim], split.axis, centroid_bounds, scale) < split.bin;
            });
            const auto mid = uint32_t(middle - order.data());
            if (mid != task.begin && mid != task.end) return mid;
        }
        return median_split(task, centroid_bounds);
    }

    Split find_sah_split(const BuildTask& task, const Aabb& centroid_bounds, float area) const {
        Split best;
        const glm::vec3 extent = centroid_bounds.extent();
        const uint32_t bin_count = options_.bin_count;
        std::array<Bin, 256> bins;
        std::array<float, 256> right_area{};
        std::array<uint32_t, 256> right_count{};
        for (int axis = 0; axis < 3; ++axis) {
            if (!(extent[axis] > 0.0f)) continue;
            const float scale = float(bin_count) / extent[axis];
            for (uint32_t b = 0; b < bin_count; ++b) bins[b] = Bin{};
            for (uint32_t i = task.begin; i < task.end; ++i) {
                const uint32_t prim = order[i];
                Bin& bin = bins[bin_of(centroids_[prim], axis, centroid_bounds, scale)];
                bin.bounds.extend(prim_bounds_[prim]);
                ++bin.count;
            }
            Aabb acc;
            uint32_t n = 0;
            for (uint32_t b = bin_count - 1; b > 0; --b) {
                acc.extend(bins[b].bounds);
                n += bins[b].count;
                right_area[b] = acc.half_area();
                right_count[b] = n;
            }
            acc = Aabb{};
            n = 0;
            for (uint32_t b = 1; b < bin_count; ++b) {
                acc.extend(bins[b - 1].bounds);
                n += bins[b - 1].count;
                if (n == 0 || right_count[b] == 0) continue;
                const float cost =
                    options_.traversal_cost * area + acc.half_area() * float(n) + right_area[b] * float(right_count[b]);
                if (cost < best.cost) {
                    best = Split{axis, b, cost, n};
                }
            }
        }
        return best;
    }

    // Splits at the median centroid along the widest centroid axis (ties broken by triangle
    // index, so the result is deterministic); used when SAH finds no split or depth runs out.
    uint32_t median_split(const BuildTask& task, const Aabb& centroid_bounds) {
        const glm::vec3 extent = centroid_bounds.extent();
        int axis = 0;
        if (extent.y > extent[axis]) axis = 1;
        if (extent.z > extent[axis]) axis = 2;
        auto* first = order.data() + task.begin;
        auto* last = order.data() + task.end;
        auto* middle = first + (last - first) / 2;
        std::nth_element(first, middle, last, [&](uint32_t a, uint32_t b) {
            const float ca = centroids_[a][axis];
            const float cb = centroids_[b][axis];
            return ca < cb || (ca == cb && a < b);
        });
        return uint32_t(middle - order.data());
    }

    BvhBuildOptions options_;
    std::vector<Aabb> prim_bounds_;
    std::vector<glm::vec3> centroids_;
};

bool finite(const glm::vec3& v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

}  // namespace

std::optional<TriangleHit> intersect_triangle(const Ray& ray, const Triangle& triangle) {
    const glm::vec3 e1 = triangle.v1 - triangle.v0;
    const glm::vec3 e2 = triangle.v2 - triangle.v0;
    const glm::vec3 p = glm::cross(ray.direction, e2);
    const float det = glm::dot(e1, p);
    if (det == 0.0f) return std::nullopt;
    const float inv_det = 1.0f / det;
    const glm::vec3 s = ray.origin - triangle.v0;
    const float u = glm::dot(s, p) * inv_det;
    if (!(u >= 0.0f && u <= 1.0f)) return std::nullopt;
    const glm::vec3 q = glm::cross(s, e1);
    const float v = glm::dot(ray.direction, q) * inv_det;
    if (!(v >= 0.0f && u + v <= 1.0f)) return std::nullopt;
    const float t = glm::dot(e2, q) * inv_det;
    if (!(t > ray.t_min && t < ray.t_max)) return std::nullopt;
    return TriangleHit{t, u, v};
}

Result<Bvh> Bvh::build(std::span<const Triangle> triangles, const BvhBuildOptions& options) {
    if (options.bin_count < 2 || options.bin_count > 256) {
        return make_error(ErrorCode::kInvalidArgument,
                          "BVH bin count must be in 2..256, got " + std::to_string(options.bin_count));
    }
    if (options.max_leaf_size < 1 || options.max_leaf_size > 16) {
        return make_error(ErrorCode::kInvalidArgument,
                          "BVH leaf size must be in 1..16, got " + std::to_string(options.max_leaf_size));
    }
    if (!(options.traversal_cost >= 0.0f) || !std::isfinite(options.traversal_cost)) {
        return make_error(ErrorCode::kInvalidArgument, "BVH traversal cost must be finite and >= 0");
    }
    if (triangles.size() >= size_t(std::numeric_limits<uint32_t>::max()) / 2) {
        return make_error(ErrorCode::kInvalidArgument,
                          "too many triangles for one BVH: " + std::to_string(triangles.size()));
    }
    for (size_t i = 0; i < triangles.size(); ++i) {
        const Triangle& t = triangles[i];
        if (!finite(t.v0) || !finite(t.v1) || !finite(t.v2)) {
            return make_error(ErrorCode::kInvalidArgument,
                              "triangle " + std::to_string(i) + " has a non-finite vertex");
        }
    }

    Builder builder(triangles, options);
    builder.run();

    Bvh bvh;
    bvh.nodes_ = std::move(builder.nodes);
    bvh.order_ = std::move(builder.order);
    bvh.depth_ = builder.depth;
    bvh.triangles_.reserve(triangles.size());
    for (uint32_t prim : bvh.order_) bvh.triangles_.push_back(triangles[prim]);
    return bvh;
}

template <bool kAnyHit>
std::optional<BvhHit> Bvh::traverse(const Ray& ray) const {
    if (nodes_.empty()) return std::nullopt;
    const glm::vec3 inv_direction = safe_inverse(ray.direction);
    float closest = ray.t_max;
    std::optional<BvhHit> best;
    float t_enter = 0.0f;
    if (!intersect_box(nodes_[0].bounds, ray.origin, inv_direction, ray.t_min, closest, t_enter)) {
        return std::nullopt;
    }

    std::array<uint32_t, kBvhMaxDepth> stack{};
    std::array<float, kBvhMaxDepth> stack_t{};
    uint32_t size = 0;
    uint32_t node = 0;
    for (;;) {
        const BvhNode& n = nodes_[node];
        if (n.is_leaf()) {
            for (uint32_t i = n.first; i < n.first + n.count; ++i) {
                Ray r = ray;
                r.t_max = closest;
                if (const auto hit = intersect_triangle(r, triangles_[i])) {
                    closest = hit->t;
                    best = BvhHit{hit->t, hit->u, hit->v, order_[i]};
                    if constexpr (kAnyHit) return best;
                }
            }
        } else {
            uint32_t near_node = node + 1;
            uint32_t far_node = n.first;
            float t_near = 0.0f;
            float t_far = 0.0f;
            const bool hit_near =
                intersect_box(nodes_[near_node].bounds, ray.origin, inv_direction, ray.t_min, closest, t_near);
            const bool hit_far =
                intersect_box(nodes_[far_node].bounds, ray.origin, inv_direction, ray.t_min, closest, t_far);
            if (hit_near && hit_far) {
                if (t_far < t_near) {
                    std::swap(near_node, far_node);
                    std::swap(t_near, t_far);
                }
                assert(size < kBvhMaxDepth);
                stack[size] = far_node;
                stack_t[size] = t_far;
                ++size;
                node = near_node;
                continue;
            }
            if (hit_near || hit_far) {
                node = hit_near ? near_node : far_node;
                continue;
            }
        }
        bool next = false;
        while (size > 0) {
            --size;
            if (stack_t[size] <= closest) {
                node = stack[size];
                next = true;
                break;
            }
        }
        if (!next) break;
    }
    return best;
}

std::optional<BvhHit> Bvh::intersect(const Ray& ray) const {
    return traverse<false>(ray);
}

bool Bvh::occluded(const Ray& ray) const {
    return traverse<true>(ray).has_value();
}

}  // namespace himalaya::scene
