#pragma once
// The activation-arena planner of the GPU UNet: offsets for tensors with lifetimes, largest first,
// each at the lowest offset where it overlaps no tensor alive at the same time (as OIDN's
// core/arena_planner.cpp and vk_oidn do). GPU-free, so it is unit-tested on its own.
//
// Threading: free functions with no shared state.
#include <cstdint>
#include <span>
#include <vector>

namespace himalaya::denoise {

// A tensor to place: its size and the steps it is alive in, both ends included.
struct ArenaTensor {
    uint64_t size = 0;
    int first = 0;  // step that writes it
    int last = 0;   // last step that reads it
};

struct ArenaPlan {
    std::vector<uint64_t> offsets;  // per tensor, in the order given
    uint64_t size = 0;              // bytes (or elements) the arena needs
};

// Places every tensor; offsets are multiples of `alignment` (>= 1). Tensors whose lifetimes
// overlap never overlap in memory.
[[nodiscard]] ArenaPlan plan_arena(std::span<const ArenaTensor> tensors, uint64_t alignment = 1);

}  // namespace himalaya::denoise
