#include <himalaya/denoise/unet/unet_tiling.h>

#include <algorithm>

namespace himalaya::denoise {
namespace {

constexpr uint32_t kMinAlignment = 16;

int64_t ceil_div(int64_t a, int64_t b) {
    return (a + b - 1) / b;
}
int64_t round_up(int64_t a, int64_t b) {
    return ceil_div(a, b) * b;
}
// Smallest value >= a that is congruent to c modulo b.
int64_t round_up(int64_t a, int64_t b, int64_t c) {
    return (a + b - c - 1) / b * b + c;
}

// Shrinks one axis the way OIDN does.
void shrink(int64_t size, int64_t overlap, int64_t alignment, int64_t pad, int64_t min_tile, int64_t& tile,
            int64_t& count) {
    const int64_t margin = 2 * overlap + pad;
    const int64_t t = ceil_div(size + margin * count, count + 1);
    tile = std::min(std::max(round_up(t, alignment, pad), min_tile), tile - alignment);
    count = std::max<int64_t>(ceil_div(size - margin, tile - margin), 1);
}

}  // namespace

UnetTilePlan plan_unet_tiles(uint32_t width, uint32_t height, const UnetTileRules& rules) {
    const int64_t ov = rules.overlap;
    const int64_t al = std::max<int64_t>(rules.alignment, kMinAlignment);
    const int64_t w = width;
    const int64_t h = height;
    int64_t tile_h = round_up(h, kMinAlignment);
    int64_t tile_w = round_up(w, kMinAlignment);
    const int64_t pad_h = tile_h % al;
    const int64_t pad_w = tile_w % al;
    int64_t count_h = 1;
    int64_t count_w = 1;
    const int64_t min_dim = rules.min_tile ? int64_t(rules.min_tile) : std::max<int64_t>(4 * ov, 768);
    const int64_t min_tile_h = round_up(min_dim, al, pad_h);
    const int64_t min_tile_w = round_up(min_dim, al, pad_w);
    auto too_big = [&] {
        if (rules.max_pixels && uint64_t(tile_h * tile_w) > rules.max_pixels) return true;
        return rules.fits && !rules.fits(uint32_t(tile_w), uint32_t(tile_h));
    };
    while (too_big()) {
        if (tile_h > min_tile_h && tile_h > tile_w) {
            shrink(h, ov, al, pad_h, min_tile_h, tile_h, count_h);
        } else if (tile_w > min_tile_w) {
            shrink(w, ov, al, pad_w, min_tile_w, tile_w, count_w);
        } else {
            break;  // smallest tile: run at this size regardless
        }
    }

    UnetTilePlan plan;
    plan.tile_width = uint32_t(tile_w);
    plan.tile_height = uint32_t(tile_h);
    plan.count_x = uint32_t(count_w);
    plan.count_y = uint32_t(count_h);
    struct Span {
        int64_t in, in_size, tensor, out, out_size;
    };
    auto place = [&](int64_t i, int64_t count, int64_t size, int64_t tile, int64_t pad) {
        Span s{};
        s.in = i * (tile - 2 * ov - pad);
        const int64_t ob = i > 0 ? ov : 0;
        const int64_t oe = i < count - 1 ? ov + pad : 0;
        s.in_size = std::min(size - s.in, tile);
        s.tensor = tile - round_up(s.in_size, kMinAlignment);
        s.out = s.in + ob;
        s.out_size = s.in_size - ob - oe;
        return s;
    };
    for (int64_t i = 0; i < count_h; ++i) {
        const Span sy = place(i, count_h, h, tile_h, pad_h);
        for (int64_t j = 0; j < count_w; ++j) {
            const Span sx = place(j, count_w, w, tile_w, pad_w);
            UnetTile t;
            t.in_x = uint32_t(sx.in);
            t.in_y = uint32_t(sy.in);
            t.in_width = uint32_t(sx.in_size);
            t.in_height = uint32_t(sy.in_size);
            t.tensor_x = uint32_t(sx.tensor);
            t.tensor_y = uint32_t(sy.tensor);
            t.out_x = uint32_t(sx.out);
            t.out_y = uint32_t(sy.out);
            t.out_width = uint32_t(sx.out_size);
            t.out_height = uint32_t(sy.out_size);
            plan.tiles.push_back(t);
        }
    }
    return plan;
}

}  // namespace himalaya::denoise
