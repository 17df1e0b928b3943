#include <himalaya/passes/display_lut.h>

#include <algorithm>
#include <cmath>

namespace himalaya::passes {

double display_lut_shaper(const DisplayLut& lut, double x) {
    if (std::isnan(x) || x <= 0.0) return 0.0;
    const double e = std::log2(x / 0.18);
    return std::clamp((e - lut.shaper_min_ev) / (double(lut.shaper_max_ev) - lut.shaper_min_ev), 0.0, 1.0);
}

double display_lut_unshaper(const DisplayLut& lut, double t) {
    return 0.18 * std::exp2(lut.shaper_min_ev + t * (double(lut.shaper_max_ev) - lut.shaper_min_ev));
}

void apply_display_lut_reference(const DisplayLut& lut, const double in[3], double out[3]) {
    const int n = int(lut.size);
    double f[3];
    int i0[3];
    for (int c = 0; c < 3; ++c) {
        const double x = display_lut_shaper(lut, in[c]) * double(n - 1);
        i0[c] = std::min(int(std::floor(x)), n - 2);
        f[c] = x - double(i0[c]);
    }
    const auto at = [&](int dr, int dg, int db, int c) {
        const size_t index = ((size_t(i0[2] + db) * n + size_t(i0[1] + dg)) * n + size_t(i0[0] + dr)) * 3 + c;
        return double(lut.rgb[index]);
    };
    // Trilinear (the shader: one hardware-trilinear read of the 3D texture).
    for (int c = 0; c < 3; ++c) {
        double v = 0.0;
        for (int corner = 0; corner < 8; ++corner) {
            const int dr = corner & 1, dg = (corner >> 1) & 1, db = corner >> 2;
            const double w = (dr ? f[0] : 1.0 - f[0]) * (dg ? f[1] : 1.0 - f[1]) * (db ? f[2] : 1.0 - f[2]);
            v += w * at(dr, dg, db, c);
        }
        out[c] = v;
    }
}

DisplayLut make_shaper_display_lut(uint32_t size) {
    DisplayLut lut;
    lut.size = size;
    lut.description = "shaper identity " + std::to_string(size) + "^3";
    lut.rgb.resize(size_t(size) * size * size * 3);
    for (uint32_t b = 0; b < size; ++b) {
        for (uint32_t g = 0; g < size; ++g) {
            for (uint32_t r = 0; r < size; ++r) {
                const size_t i = ((size_t(b) * size + g) * size + r) * 3;
                lut.rgb[i] = float(r) / float(size - 1);
                lut.rgb[i + 1] = float(g) / float(size - 1);
                lut.rgb[i + 2] = float(b) / float(size - 1);
            }
        }
    }
    return lut;
}

}  // namespace himalaya::passes
