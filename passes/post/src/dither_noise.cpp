#include <himalaya/passes/dither_noise.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace himalaya::passes {

namespace {

// Gaussian energy (sigma 1.5, Ulichney's choice) of the set pixels around every pixel of a torus,
// kept up to date as pixels are set or cleared.
class Energy {
public:
    explicit Energy(uint32_t size) : size_(size), energy_(size_t(size) * size, 0.0) {
        for (int d = -kRadius; d <= kRadius; ++d) kernel_[d + kRadius] = std::exp(-double(d * d) / (2.0 * 1.5 * 1.5));
    }
    void add(size_t index, double sign) {
        const int x0 = int(index % size_), y0 = int(index / size_);
        const int mask = int(size_) - 1;
        for (int dy = -kRadius; dy <= kRadius; ++dy) {
            const size_t row = size_t((y0 + dy) & mask) * size_;
            const double wy = sign * kernel_[dy + kRadius];
            for (int dx = -kRadius; dx <= kRadius; ++dx)
                energy_[row + size_t((x0 + dx) & mask)] += wy * kernel_[dx + kRadius];
        }
    }
    // The set pixel with the most energy (tightest cluster) or the clear one with the least (largest void).
    [[nodiscard]] size_t extreme(const std::vector<uint8_t>& set, bool cluster) const {
        size_t best = 0;
        double best_energy = cluster ? -1e300 : 1e300;
        for (size_t i = 0; i < energy_.size(); ++i) {
            if (bool(set[i]) != cluster) continue;
            if (cluster ? energy_[i] > best_energy : energy_[i] < best_energy) {
                best_energy = energy_[i];
                best = i;
            }
        }
        return best;
    }

private:
    static constexpr int kRadius = 6;
    uint32_t size_;
    std::vector<double> energy_;
    double kernel_[2 * kRadius + 1];
};

}  // namespace

std::vector<uint32_t> void_and_cluster_ranks(uint32_t size, uint32_t seed) {
    const size_t count = size_t(size) * size;
    std::vector<uint8_t> initial(count, 0);
    Energy energy(size);
    // Initial binary pattern: 10% random pixels, relaxed until the tightest cluster is the largest void.
    std::mt19937 rng(seed);
    const size_t ones = count / 10;
    for (size_t placed = 0; placed < ones;) {
        const size_t i = rng() % count;
        if (initial[i]) continue;
        initial[i] = 1;
        energy.add(i, 1.0);
        ++placed;
    }
    for (size_t guard = 0; guard < 4 * count; ++guard) {
        const size_t cluster = energy.extreme(initial, true);
        initial[cluster] = 0;
        energy.add(cluster, -1.0);
        const size_t hole = energy.extreme(initial, false);
        initial[hole] = 1;
        energy.add(hole, 1.0);
        if (hole == cluster) break;
    }
    std::vector<uint32_t> rank(count, 0);
    // Phase 1: ranks below `ones`, removing the tightest cluster each time (on a copy).
    {
        std::vector<uint8_t> set = initial;
        Energy e(size);
        for (size_t i = 0; i < count; ++i) {
            if (set[i]) e.add(i, 1.0);
        }
        for (size_t r = ones; r-- > 0;) {
            const size_t cluster = e.extreme(set, true);
            set[cluster] = 0;
            e.add(cluster, -1.0);
            rank[cluster] = uint32_t(r);
        }
    }
    // Phase 2 and 3: the other ranks, filling the largest void each time.
    std::vector<uint8_t> set = initial;
    for (size_t r = ones; r < count; ++r) {
        const size_t hole = energy.extreme(set, false);
        set[hole] = 1;
        energy.add(hole, 1.0);
        rank[hole] = uint32_t(r);
    }
    return rank;
}

double triangular_from_rank(uint32_t rank, uint32_t count) {
    const double u = (double(rank) + 0.5) / double(count);
    return u < 0.5 ? std::sqrt(2.0 * u) - 1.0 : 1.0 - std::sqrt(2.0 - 2.0 * u);
}

std::span<const uint8_t> dither_noise_rgba8() {
    static const std::vector<uint8_t> texels = [] {
        const uint32_t count = kDitherNoiseSize * kDitherNoiseSize;
        std::vector<uint8_t> out(size_t(count) * 4, 255);
        for (uint32_t c = 0; c < 3; ++c) {
            const std::vector<uint32_t> rank = void_and_cluster_ranks(kDitherNoiseSize, 0x5eed0u + c);
            for (uint32_t i = 0; i < count; ++i) {
                const double n = triangular_from_rank(rank[i], count);
                out[size_t(i) * 4 + c] = uint8_t(std::lround((n + 1.0) * 0.5 * 255.0));
            }
        }
        return out;
    }();
    return texels;
}

}  // namespace himalaya::passes
