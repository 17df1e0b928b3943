#include <himalaya/denoise/gpu/arena_plan.h>

#include <algorithm>
#include <numeric>

namespace himalaya::denoise {

ArenaPlan plan_arena(std::span<const ArenaTensor> tensors, uint64_t alignment) {
    alignment = std::max<uint64_t>(alignment, 1);
    ArenaPlan plan;
    plan.offsets.assign(tensors.size(), 0);
    std::vector<size_t> order(tensors.size());
    std::iota(order.begin(), order.end(), size_t(0));
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return tensors[a].size > tensors[b].size; });
    std::vector<size_t> placed;
    for (const size_t t : order) {
        const ArenaTensor& tensor = tensors[t];
        // Memory ranges of the placed tensors alive at the same time, by offset.
        std::vector<std::pair<uint64_t, uint64_t>> busy;
        for (const size_t p : placed) {
            const ArenaTensor& other = tensors[p];
            if (other.first <= tensor.last && tensor.first <= other.last)
                busy.emplace_back(plan.offsets[p], plan.offsets[p] + other.size);
        }
        std::sort(busy.begin(), busy.end());
        uint64_t offset = 0;
        for (const auto& [begin, end] : busy) {
            if (offset + tensor.size <= begin) break;  // fits in the gap before this range
            offset = std::max(offset, (end + alignment - 1) / alignment * alignment);
        }
        plan.offsets[t] = offset;
        plan.size = std::max(plan.size, offset + tensor.size);
        placed.push_back(t);
    }
    return plan;
}

}  // namespace himalaya::denoise
