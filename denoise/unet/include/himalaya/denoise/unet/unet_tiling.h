#pragma once
// OIDN's tile-size rule and tile placement (docs/unet.md, "Tiling"): tiles overlap by the
// network's tile overlap, start on 16-px boundaries, and their overlaps are cropped, not blended.
#include <cstdint>
#include <functional>
#include <vector>

namespace himalaya::denoise {

struct UnetTileRules {
    uint32_t overlap = 96;  // 96 UNet, 112 UNetLarge
    uint32_t alignment = 16;
    uint32_t min_tile = 0;                    // 0: OIDN's max(4 * overlap, 768)
    uint64_t max_pixels = 2160ull * 2160ull;  // per-tile pixel cap; 0 = none (memory-capped mode)
    // Whether a tile of (width, height) fits the memory budget; empty = always.
    std::function<bool(uint32_t width, uint32_t height)> fits;
};

// One tile: the input region it reads, where that region sits in the tile tensor, and the part of
// its output that is kept (image coordinates).
struct UnetTile {
    uint32_t in_x = 0, in_y = 0, in_width = 0, in_height = 0;      // image region read
    uint32_t tensor_x = 0, tensor_y = 0;                           // its offset in the tile tensor
    uint32_t out_x = 0, out_y = 0, out_width = 0, out_height = 0;  // image region written
};

struct UnetTilePlan {
    uint32_t tile_width = 0;  // tile tensor size (multiples of 16)
    uint32_t tile_height = 0;
    uint32_t count_x = 1;
    uint32_t count_y = 1;
    std::vector<UnetTile> tiles;  // row-major
};

// The plan OIDN makes for an image of width x height (both > 0).
[[nodiscard]] UnetTilePlan plan_unet_tiles(uint32_t width, uint32_t height, const UnetTileRules& rules);

}  // namespace himalaya::denoise
