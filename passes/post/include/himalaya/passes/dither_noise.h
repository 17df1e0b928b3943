#pragma once
// The TonemappingPass's dither noise: a tiled 64 x 64 blue-noise texture (void and cluster,
// Ulichney 1993), one independent pattern per colour channel, remapped from uniform ranks to a
// triangular PDF on (-1, 1) and stored as R8G8B8A8_UNORM bytes round((n + 1) / 2 * 255); the
// shader adds n times one 8-bit step. Blue noise keeps the error out of the low frequencies the eye
// sees; one texel fetch replaces a per-pixel hash.
//
// Threading: pure functions; dither_noise_rgba8() computes its table once (thread-safe) and keeps it.
#include <cstdint>
#include <span>
#include <vector>

namespace himalaya::passes {

inline constexpr uint32_t kDitherNoiseSize = 64;

// Void-and-cluster ranks of a size x size torus (size a power of two >= 4): a permutation of
// 0..size^2-1, row-major; the pixels of rank < k form a blue-noise pattern for every k.
[[nodiscard]] std::vector<uint32_t> void_and_cluster_ranks(uint32_t size, uint32_t seed);
// The triangular-PDF value on (-1, 1) of rank `rank` of `count` (inverse CDF at (rank + 1/2) / count).
[[nodiscard]] double triangular_from_rank(uint32_t rank, uint32_t count);
// kDitherNoiseSize^2 RGBA8 texels (alpha 255), computed on first use.
[[nodiscard]] std::span<const uint8_t> dither_noise_rgba8();

}  // namespace himalaya::passes
