// Backend "atrous": edge-avoiding à-trous wavelet filter on the CPU (see atrous_backend.h).
//
// Layout for speed: every image lives in structure-of-arrays planes, and each pass works one row
// at a time, tap by tap: for one tap offset it sweeps the whole row, accumulating into per-row
// sums. The inner loops are then branch-free sweeps over contiguous floats that compilers
// vectorise. Every pixel sums its taps in the same fixed order whatever the thread split, so the
// output is bit-identical for any thread count.
// The sweeps are written for the vectoriser, but GCC's -O2 leaves them scalar: its cheap cost
// model refuses loops with a remainder, and while FP traps are honoured it will not turn the
// selects of FP results into branch-free code. Neither option changes a result (no
// reassociation). They must come before any include: GCC does not inline functions compiled
// with other options (std::min, ...) into these loops.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize("-fvect-cost-model=dynamic", "-fno-trapping-math")
#endif
#include <himalaya/denoise/atrous_backend.h>

#include <himalaya/base/color.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <exception>
#include <functional>
#include <new>
#include <system_error>
#include <thread>
#include <type_traits>
#include <vector>

#if defined(__GNUC__)
#define HIMALAYA_ATROUS_INLINE inline __attribute__((always_inline))
#else
#define HIMALAYA_ATROUS_INLINE inline
#endif
// Before a sweep: its accumulators never alias its inputs, so no run-time alias checks needed.
#if defined(__GNUC__) && !defined(__clang__)
#define HIMALAYA_ATROUS_SWEEP _Pragma("GCC ivdep")
#else
#define HIMALAYA_ATROUS_SWEEP
#endif

namespace himalaya::denoise {

namespace {

constexpr float kKernel[5] = {1.0f / 16.0f, 1.0f / 4.0f, 3.0f / 8.0f, 1.0f / 4.0f, 1.0f / 16.0f};
constexpr float kGauss3[3] = {0.25f, 0.5f, 0.25f};
constexpr float kDemodulationEps = 0.01f;    // albedo below this demodulates as this
constexpr float kLuminanceEps = 1e-4f;       // floor of the luminance sigma (exposure-normalised units)
constexpr float kMaxExponent = 30.0f;        // taps weighted below e^-30 count as 0
constexpr float kMaxRadiance = 1e15f;        // working-radiance cap (mid grey is 0.18): squares stay finite
constexpr uint32_t kMaxNormalPowerLog2 = 8;  // normal power up to 256
constexpr uint32_t kCancelCheckRows = 8;     // rows between cancellation polls inside a pass
constexpr uint32_t kChunkColumns = 128;      // columns swept per tap before moving to the next tap

HIMALAYA_ATROUS_INLINE float luminance(float r, float g, float b) {
    return base::luminance(r, g, b);
}

float finite_or_zero(float v) {
    return std::isfinite(v) ? v : 0.0f;
}

// e^-x for 0 <= x <= kMaxExponent, to about 2e-4 relative: 2^-(x log2 e) split into an integer
// power (exponent bits) and a fraction (degree-5 Taylor polynomial). Weights need no more, and
// unlike std::exp this vectorises.
HIMALAYA_ATROUS_INLINE float exp_neg(float x) {
    const float t = -x * 1.44269504f;  // in [-43.3, 0]
    const int i = int(t);              // truncates towards zero: fraction in (-1, 0]
    const float f = (t - float(i)) * 0.69314718f;
    const float p = 1.0f + f * (1.0f + f * (0.5f + f * (1.0f / 6.0f + f * (1.0f / 24.0f + f * (1.0f / 120.0f)))));
    return p * std::bit_cast<float>(uint32_t(i + 127) << 23);
}

// Demodulated radiance and its estimated luminance variance, one plane each.
struct Radiance {
    std::vector<float> r, g, b, var;
    void resize(size_t n) {
        r.resize(n);
        g.resize(n);
        b.resize(n);
        var.resize(n);
    }
    void swap(Radiance& o) noexcept {
        r.swap(o.r);
        g.swap(o.g);
        b.swap(o.b);
        var.swap(o.var);
    }
};

// Guides: albedo in [0,1] and unit normal (0 when absent); nv is 1 where the pixel has a normal.
struct Guides {
    std::vector<float> ar, ag, ab, nx, ny, nz, nv;
    void resize(size_t n) {
        for (std::vector<float>* plane : {&ar, &ag, &ab, &nx, &ny, &nz, &nv}) plane->resize(n);
    }
};

// Raw pointers into the planes, offset to where a sweep starts, so the sweeps index plain arrays
// from 0 (consecutive accesses the vectoriser recognises).
struct RadianceIn {
    const float *r, *g, *b, *var;
    explicit RadianceIn(const Radiance& p) : r(p.r.data()), g(p.g.data()), b(p.b.data()), var(p.var.data()) {}
    [[nodiscard]] RadianceIn at(size_t offset) const {
        RadianceIn o = *this;
        o.r += offset;
        o.g += offset;
        o.b += offset;
        o.var += offset;
        return o;
    }
    [[nodiscard]] float luminance_at(size_t i) const { return luminance(r[i], g[i], b[i]); }
};
struct GuideIn {
    const float *ar, *ag, *ab, *nx, *ny, *nz, *nv;
    explicit GuideIn(const Guides& g)
        : ar(g.ar.data()),
          ag(g.ag.data()),
          ab(g.ab.data()),
          nx(g.nx.data()),
          ny(g.ny.data()),
          nz(g.nz.data()),
          nv(g.nv.data()) {}
    [[nodiscard]] GuideIn at(size_t offset) const {
        GuideIn o = *this;
        o.ar += offset;
        o.ag += offset;
        o.ab += offset;
        o.nx += offset;
        o.ny += offset;
        o.nz += offset;
        o.nv += offset;
        return o;
    }
};

// Everything a pass needs to know about the job.
struct Job {
    uint32_t width = 0;
    uint32_t height = 0;
    float square_mask[kMaxNormalPowerLog2] = {};  // 1 for each of the normal power's squarings
    float inv_sigma_albedo2 = 100.0f;
    float sigma_luminance = 4.0f;
    float firefly_factor = 2.0f;
    const DenoiseControl* control = nullptr;

    [[nodiscard]] bool stop(uint32_t y, uint32_t y0) const {
        return (y - y0) % kCancelCheckRows == 0 && control->cancelled();
    }
};

// Normal weight between pixel i of gp and pixel i of gq: both without a normal count as alike,
// one without as different, otherwise max(0, dot)^(2^power_log2). The squarings are a fixed
// sequence, each enabled by a 0/1 mask (d * (d m + 1 - m) is exactly d^2 or d), so the sweeps
// stay branch-free.
HIMALAYA_ATROUS_INLINE float normal_weight(const GuideIn& gp, const GuideIn& gq, size_t i, const float* square_mask) {
    float d = std::max(0.0f, gp.nx[i] * gq.nx[i] + gp.ny[i] * gq.ny[i] + gp.nz[i] * gq.nz[i]);
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC unroll 8
#endif
    for (uint32_t k = 0; k < kMaxNormalPowerLog2; ++k) d *= d * square_mask[k] + (1.0f - square_mask[k]);
    const float vp = gp.nv[i], vq = gq.nv[i];
    return vp * vq * d + (1.0f - vp) * (1.0f - vq);
}

// Albedo term of the edge-stopping exponent.
HIMALAYA_ATROUS_INLINE float albedo_exponent(const GuideIn& gp, const GuideIn& gq, size_t i, float inv_sigma2) {
    const float dr = gp.ar[i] - gq.ar[i], dg = gp.ag[i] - gq.ag[i], db = gp.ab[i] - gq.ab[i];
    return (dr * dr + dg * dg + db * db) * inv_sigma2;
}

// Guide-only weight (normal x albedo).
template <bool kAlbedo, bool kNormal>
HIMALAYA_ATROUS_INLINE float guide_weight(const Job& job, const GuideIn& gp, const GuideIn& gq, size_t i) {
    float w = 1.0f;
    if constexpr (kNormal) w = normal_weight(gp, gq, i, job.square_mask);
    if constexpr (kAlbedo) {
        const float e = albedo_exponent(gp, gq, i, job.inv_sigma_albedo2);
        w = e < kMaxExponent ? w * exp_neg(std::min(e, kMaxExponent)) : 0.0f;
    }
    return w;
}

// One tap offset (dx, dy) of a row sweep: the range of centre columns whose tap lies inside the
// image, and the plane offsets of the first centre pixel and of its tap.
struct Tap {
    size_t x0 = 0;      // first centre column
    size_t count = 0;   // centre columns swept (0: the tap row is outside the image)
    size_t centre = 0;  // plane offset of pixel (x0, y)
    size_t tap = 0;     // plane offset of pixel (x0 + dx, y + dy)
};

// The tap (dx, dy) of the centre columns [c0, c1) of row y.
Tap make_tap(uint32_t width, uint32_t height, uint32_t y, uint32_t c0, uint32_t c1, int dx, int dy) {
    Tap t;
    const int qy = int(y) + dy;
    const int x0 = std::max(int(c0), -dx);
    const int x1 = std::min(int(c1), int(width) - std::max(0, dx));
    if (qy < 0 || qy >= int(height) || x1 <= x0) return t;
    t.x0 = size_t(x0);
    t.count = size_t(x1 - x0);
    t.centre = size_t(y) * width + t.x0;
    t.tap = size_t(qy) * width + size_t(x0 + dx);
    return t;
}

// Calls fn(tap, kx, ky) for every tap (kx, ky in -radius..radius, `step` pixels apart) of row y,
// one chunk of kChunkColumns centre columns at a time, so a chunk's accumulators and guides stay
// in the L1 cache across its taps. Each pixel still sees its taps in the same order.
template <typename Fn>
HIMALAYA_ATROUS_INLINE void for_each_tap(const Job& job, uint32_t y, int radius, int step, Fn&& fn) {
    for (uint32_t c0 = 0; c0 < job.width; c0 += kChunkColumns) {
        const uint32_t c1 = std::min(job.width, c0 + kChunkColumns);
        for (int ky = -radius; ky <= radius; ++ky) {
            for (int kx = -radius; kx <= radius; ++kx) {
                const Tap t = make_tap(job.width, job.height, y, c0, c1, kx * step, ky * step);
                if (t.count > 0) fn(t, kx, ky);
            }
        }
    }
}

// Per-thread row accumulators.
struct RowScratch {
    std::vector<float> a, b, c, d, e;
    explicit RowScratch(uint32_t width) : a(width), b(width), c(width), d(width), e(width) {}
    void clear() {
        for (std::vector<float>* v : {&a, &b, &c, &d, &e}) std::fill(v->begin(), v->end(), 0.0f);
    }
};

// Clamps each pixel's luminance to factor x the 3rd-brightest luminance of its 5x5 neighbours
// (scaling RGB, so hue is kept). Isolated fireflies go; highlights of three or more pixels stay.
void suppress_fireflies(const Job& shared_job, const Radiance& in_planes, Radiance& out_planes, uint32_t y0,
                        uint32_t y1) {
    const Job job = shared_job;  // a local copy: its fields provably alias nothing in the sweeps
    const RadianceIn in(in_planes);
    RowScratch rs(job.width);
    for (uint32_t y = y0; y < y1; ++y) {
        if (job.stop(y, y0)) return;
        rs.clear();
        for_each_tap(job, y, 2, 1, [&](const Tap& t, int kx, int ky) {
            if (kx == 0 && ky == 0) return;
            const RadianceIn q = in.at(t.tap);
            float* __restrict t0 = rs.a.data() + t.x0;
            float* __restrict t1 = rs.b.data() + t.x0;
            float* __restrict t2 = rs.c.data() + t.x0;
            HIMALAYA_ATROUS_SWEEP
            for (size_t i = 0; i < t.count; ++i) {
                const float l = q.luminance_at(i);
                // Insert l into the descending triple (t0, t1, t2).
                t2[i] = std::max(t2[i], std::min(t1[i], l));
                t1[i] = std::max(t1[i], std::min(t0[i], l));
                t0[i] = std::max(t0[i], l);
            }
        });
        const size_t row = size_t(y) * job.width;
        const RadianceIn c = in.at(row);
        float* __restrict r = out_planes.r.data() + row;
        float* __restrict g = out_planes.g.data() + row;
        float* __restrict b = out_planes.b.data() + row;
        float* __restrict var = out_planes.var.data() + row;
        const float* __restrict third = rs.c.data();
        HIMALAYA_ATROUS_SWEEP
        for (size_t i = 0; i < job.width; ++i) {
            const float l = c.luminance_at(i);
            const float limit = job.firefly_factor * third[i];
            const float ratio = limit / std::max(l, 1e-30f);
            const float s = l > limit ? ratio : 1.0f;
            r[i] = c.r[i] * s;
            g[i] = c.g[i] * s;
            b[i] = c.b[i] * s;
            var[i] = 0.0f;
        }
    }
}

// Estimates each pixel's luminance variance from its guide-weighted 5x5 neighbourhood.
template <bool kAlbedo, bool kNormal>
void estimate_variance(const Job& shared_job, const Radiance& in_planes, const Guides& guides, Radiance& out_planes,
                       uint32_t y0, uint32_t y1) {
    const Job job = shared_job;  // a local copy: its fields provably alias nothing in the sweeps
    const RadianceIn in(in_planes);
    const GuideIn g(guides);
    RowScratch rs(job.width);
    for (uint32_t y = y0; y < y1; ++y) {
        if (job.stop(y, y0)) return;
        rs.clear();
        for_each_tap(job, y, 2, 1, [&](const Tap& t, int kx, int ky) {
            const RadianceIn q = in.at(t.tap);
            const GuideIn gp = g.at(t.centre), gq = g.at(t.tap);
            float* __restrict sw = rs.a.data() + t.x0;
            float* __restrict sl = rs.b.data() + t.x0;
            float* __restrict sl2 = rs.c.data() + t.x0;
            const float is_centre = kx == 0 && ky == 0 ? 1.0f : 0.0f;  // the centre weighs 1
            HIMALAYA_ATROUS_SWEEP
            for (size_t i = 0; i < t.count; ++i) {
                const float w = guide_weight<kAlbedo, kNormal>(job, gp, gq, i) * (1.0f - is_centre) + is_centre;
                const float l = q.luminance_at(i);
                sw[i] += w;
                sl[i] += w * l;
                sl2[i] += w * l * l;
            }
        });
        const size_t row = size_t(y) * job.width;
        const RadianceIn c = in.at(row);
        float* __restrict r = out_planes.r.data() + row;
        float* __restrict gr = out_planes.g.data() + row;
        float* __restrict b = out_planes.b.data() + row;
        float* __restrict var = out_planes.var.data() + row;
        const float* __restrict sw = rs.a.data(), * __restrict sl = rs.b.data(), * __restrict sl2 = rs.c.data();
        HIMALAYA_ATROUS_SWEEP
        for (size_t i = 0; i < job.width; ++i) {
            const float mean = sl[i] / sw[i];
            r[i] = c.r[i];
            gr[i] = c.g[i];
            b[i] = c.b[i];
            var[i] = std::max(0.0f, sl2[i] / sw[i] - mean * mean);
        }
    }
}

// One à-trous pass with taps `step` pixels apart: filters radiance with the edge-stopping
// weights and the variance with their squares (SVGF).
template <bool kAlbedo, bool kNormal>
void atrous_pass(const Job& shared_job, uint32_t step, const Radiance& in_planes, const Guides& guides,
                 Radiance& out_planes, uint32_t y0, uint32_t y1) {
    const Job job = shared_job;  // a local copy: its fields provably alias nothing in the sweeps
    const RadianceIn in(in_planes);
    const GuideIn g(guides);
    RowScratch centre_stats(job.width);  // a: variance sum, b: its weight, c: luminance sum, d: its weight
    RowScratch sums(job.width);          // a: weight, b: weight^2 x variance, c/d/e: r/g/b
    std::vector<float> reference(job.width), inv_sigma(job.width);
    const int s = int(step);
    for (uint32_t y = y0; y < y1; ++y) {
        if (job.stop(y, y0)) return;

        // Noise level and reference luminance of each centre from its 3x3 Gaussian neighbourhood
        // (the luminance one guided): a steadier variance (SVGF), and a less noisy value to
        // compare taps with, which avoids blotches where noise happens to look like an edge.
        centre_stats.clear();
        for_each_tap(job, y, 1, 1, [&](const Tap& t, int kx, int ky) {
            const float k = kGauss3[ky + 1] * kGauss3[kx + 1];
            const RadianceIn q = in.at(t.tap);
            const GuideIn gp = g.at(t.centre), gq = g.at(t.tap);
            float* __restrict vs = centre_stats.a.data() + t.x0;
            float* __restrict vw = centre_stats.b.data() + t.x0;
            float* __restrict ls = centre_stats.c.data() + t.x0;
            float* __restrict lw = centre_stats.d.data() + t.x0;
            const float is_centre = kx == 0 && ky == 0 ? 1.0f : 0.0f;  // the centre weighs k
            HIMALAYA_ATROUS_SWEEP
            for (size_t i = 0; i < t.count; ++i) {
                vs[i] += k * q.var[i];
                vw[i] += k;
                const float kg = k * (guide_weight<kAlbedo, kNormal>(job, gp, gq, i) * (1.0f - is_centre) + is_centre);
                ls[i] += kg * q.luminance_at(i);
                lw[i] += kg;
            }
        });
        {
            const float* __restrict vs = centre_stats.a.data(), * __restrict vw = centre_stats.b.data();
            const float* __restrict ls = centre_stats.c.data(), * __restrict lw = centre_stats.d.data();
            float* __restrict ref = reference.data(), * __restrict isl = inv_sigma.data();
            for (size_t i = 0; i < job.width; ++i) {
                isl[i] = 1.0f / (job.sigma_luminance * std::sqrt(vs[i] / vw[i]) + kLuminanceEps);
                ref[i] = ls[i] / lw[i];
            }
        }

        sums.clear();
        for_each_tap(job, y, 2, s, [&](const Tap& t, int kx, int ky) {
            const float k = kKernel[ky + 2] * kKernel[kx + 2];
            const RadianceIn q = in.at(t.tap);
            const GuideIn gp = g.at(t.centre), gq = g.at(t.tap);
            const float* __restrict ref = reference.data() + t.x0;
            const float* __restrict isl = inv_sigma.data() + t.x0;
            float* __restrict sw = sums.a.data() + t.x0;
            float* __restrict sv = sums.b.data() + t.x0;
            float* __restrict sr = sums.c.data() + t.x0;
            float* __restrict sg = sums.d.data() + t.x0;
            float* __restrict sb = sums.e.data() + t.x0;
            // The centre always weighs k, so the sum is > 0. Blending with a 0/1 factor instead
            // of a select keeps the sweep vectorisable, and is exact (f x 0 + 1 = 1).
            const float is_centre = kx == 0 && ky == 0 ? 1.0f : 0.0f;
            HIMALAYA_ATROUS_SWEEP
            for (size_t i = 0; i < t.count; ++i) {
                float e = std::abs(ref[i] - q.luminance_at(i)) * isl[i];
                if constexpr (kAlbedo) e += albedo_exponent(gp, gq, i, job.inv_sigma_albedo2);
                float f = exp_neg(std::min(e, kMaxExponent));
                f = e < kMaxExponent ? f : 0.0f;
                if constexpr (kNormal) f *= normal_weight(gp, gq, i, job.square_mask);
                const float w = k * (f * (1.0f - is_centre) + is_centre);
                sw[i] += w;
                sv[i] += w * w * q.var[i];
                sr[i] += w * q.r[i];
                sg[i] += w * q.g[i];
                sb[i] += w * q.b[i];
            }
        });
        const size_t row = size_t(y) * job.width;
        float* __restrict r = out_planes.r.data() + row;
        float* __restrict gr = out_planes.g.data() + row;
        float* __restrict b = out_planes.b.data() + row;
        float* __restrict var = out_planes.var.data() + row;
        const float* __restrict sw = sums.a.data(), * __restrict sv = sums.b.data();
        const float* __restrict sr = sums.c.data(), * __restrict sg = sums.d.data(), * __restrict sb = sums.e.data();
        HIMALAYA_ATROUS_SWEEP
        for (size_t i = 0; i < job.width; ++i) {
            const float inv = 1.0f / sw[i];
            r[i] = sr[i] * inv;
            gr[i] = sg[i] * inv;
            b[i] = sb[i] * inv;
            var[i] = sv[i] * inv * inv;
        }
    }
}

using RowBody = std::function<void(uint32_t, uint32_t)>;

// Runs body(y_begin, y_end) over contiguous bands of rows on up to `threads` threads (the caller's
// included). Each row's result depends only on the inputs, so the split never changes the output.
void parallel_rows(uint32_t rows, uint32_t threads, const RowBody& body) {
    const uint32_t bands = std::clamp(threads, 1u, std::max(1u, rows / 4));
    if (bands <= 1) {
        body(0, rows);
        return;
    }
    std::vector<std::thread> workers;
    workers.reserve(bands - 1);
    for (uint32_t i = 1; i < bands; ++i) {
        const uint32_t y0 = uint32_t(uint64_t(rows) * i / bands);
        const uint32_t y1 = uint32_t(uint64_t(rows) * (i + 1) / bands);
        try {
            workers.emplace_back(std::cref(body), y0, y1);
        } catch (const std::system_error&) {
            body(y0, y1);  // no more threads: do this band here
        }
    }
    body(0, uint32_t(rows / bands));
    for (std::thread& worker : workers) worker.join();
}

// OIDN's automatic input scale (base::oidn_autoexposure), on the planar radiance.
float auto_exposure(const Radiance& radiance, uint32_t width, uint32_t height) {
    return base::oidn_autoexposure(width, height, [&](uint32_t x, uint32_t y, float* rgb) {
        const size_t p = size_t(y) * width + x;
        rgb[0] = radiance.r[p];
        rgb[1] = radiance.g[p];
        rgb[2] = radiance.b[p];
    });
}

// Calls fn(std::bool_constant<albedo>, std::bool_constant<normal>) with the job's guides.
template <typename Fn>
void with_guides(bool albedo, bool normal, Fn&& fn) {
    if (albedo && normal) {
        fn(std::true_type{}, std::true_type{});
    } else if (albedo) {
        fn(std::true_type{}, std::false_type{});
    } else if (normal) {
        fn(std::false_type{}, std::true_type{});
    } else {
        fn(std::false_type{}, std::false_type{});
    }
}

Error cancelled_error() {
    return make_error(ErrorCode::kCancelled, "atrous: denoising cancelled");
}

}  // namespace

struct AtrousBackend::Scratch {
    Radiance ping;
    Radiance pong;
    Guides guides;
};

AtrousBackend::AtrousBackend(AtrousSettings settings) : settings_(settings), scratch_(std::make_unique<Scratch>()) {}

AtrousBackend::~AtrousBackend() = default;

double AtrousBackend::flops(uint32_t width, uint32_t height) const {
    const double per_pixel = double(settings_.iterations) * (25.0 * 40.0 + 9.0 * 30.0) + 25.0 * 20.0 +
                             (settings_.suppress_fireflies ? 25.0 * 6.0 : 0.0) + 60.0;
    return per_pixel * double(width) * double(height);
}

Status AtrousBackend::denoise(const DenoiseRequest& request, const DenoiseControl& control) {
    HIMALAYA_TRY(validate_request(request));
    if (control.cancelled()) return cancelled_error();
    try {
        const uint32_t width = request.color.width;
        const uint32_t height = request.color.height;
        const size_t count = size_t(width) * height;
        const uint32_t threads =
            settings_.threads ? settings_.threads : std::max(1u, std::thread::hardware_concurrency());
        const uint32_t iterations = std::min(settings_.iterations, 12u);
        const bool linearize = !request.hdr && request.srgb;
        const bool has_albedo = request.albedo.data != nullptr;
        const bool has_normal = request.normal.data != nullptr;

        Job job;
        job.width = width;
        job.height = height;
        job.control = &control;
        job.sigma_luminance = settings_.sigma_luminance;
        job.firefly_factor = settings_.firefly_factor;
        float sigma_albedo = std::max(settings_.sigma_albedo, 1e-4f);
        uint32_t normal_power_log2 = std::min(settings_.normal_power_log2, kMaxNormalPowerLog2);
        if (!request.clean_aux) {
            sigma_albedo *= 2.5f;
            normal_power_log2 = normal_power_log2 >= 2 ? normal_power_log2 - 2 : 0;
        }
        for (uint32_t i = 0; i < kMaxNormalPowerLog2; ++i) job.square_mask[i] = i < normal_power_log2 ? 1.0f : 0.0f;
        job.inv_sigma_albedo2 = 1.0f / (sigma_albedo * sigma_albedo);

        Radiance& ping = scratch_->ping;
        Radiance& pong = scratch_->pong;
        Guides& guides = scratch_->guides;
        ping.resize(count);
        pong.resize(count);
        guides.resize(count);

        const uint32_t total_steps = 3 + (settings_.suppress_fireflies ? 1 : 0) + iterations;
        uint32_t steps_done = 0;
        auto finish_step = [&]() -> bool {
            if (control.cancelled()) return false;
            control.report(float(++steps_done) / float(total_steps + 1));
            return true;
        };
        auto run = [&](const RowBody& body) -> bool {
            parallel_rows(height, threads, body);
            return finish_step();
        };

        // 1. Load: sanitise and convert every view once into contiguous planes.
        const bool loaded = run([&](uint32_t y0, uint32_t y1) {
            for (uint32_t y = y0; y < y1; ++y) {
                if (job.stop(y, y0)) return;
                for (uint32_t x = 0; x < width; ++x) {
                    const size_t p = size_t(y) * width + x;
                    float c[3];
                    for (uint32_t k = 0; k < 3; ++k) {
                        float v = finite_or_zero(request.color.load(x, y, k));
                        if (request.hdr) {
                            v = std::max(v, 0.0f);
                        } else {
                            v = std::clamp(v, 0.0f, 1.0f);
                            if (linearize) v = base::linear_from_srgb(v);
                        }
                        c[k] = v;
                    }
                    ping.r[p] = c[0];
                    ping.g[p] = c[1];
                    ping.b[p] = c[2];
                    ping.var[p] = 0.0f;
                    float a[3] = {0.0f, 0.0f, 0.0f};
                    if (has_albedo) {
                        for (uint32_t k = 0; k < 3; ++k) {
                            a[k] = std::clamp(finite_or_zero(request.albedo.load(x, y, k)), 0.0f, 1.0f);
                        }
                    }
                    guides.ar[p] = a[0];
                    guides.ag[p] = a[1];
                    guides.ab[p] = a[2];
                    float n[3] = {0.0f, 0.0f, 0.0f};
                    float valid = 0.0f;
                    if (has_normal) {
                        for (uint32_t k = 0; k < 3; ++k) {
                            n[k] = std::clamp(finite_or_zero(request.normal.load(x, y, k)), -1.0f, 1.0f);
                        }
                        const float len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
                        if (len > 1e-6f) {
                            for (float& v : n) v /= len;
                            valid = 1.0f;
                        } else {
                            n[0] = n[1] = n[2] = 0.0f;
                        }
                    }
                    guides.nx[p] = n[0];
                    guides.ny[p] = n[1];
                    guides.nz[p] = n[2];
                    guides.nv[p] = valid;
                }
            }
        });
        if (!loaded) return cancelled_error();

        // 2. Exposure normalisation and albedo demodulation.
        float scale = request.input_scale;
        if (std::isnan(scale)) scale = request.hdr ? auto_exposure(ping, width, height) : 1.0f;
        const bool demodulated = run([&](uint32_t y0, uint32_t y1) {
            for (size_t p = size_t(y0) * width; p < size_t(y1) * width; ++p) {
                float sr = scale, sg = scale, sb = scale;
                if (has_albedo) {
                    sr /= std::max(guides.ar[p], kDemodulationEps);
                    sg /= std::max(guides.ag[p], kDemodulationEps);
                    sb /= std::max(guides.ab[p], kDemodulationEps);
                }
                ping.r[p] = std::min(ping.r[p] * sr, kMaxRadiance);
                ping.g[p] = std::min(ping.g[p] * sg, kMaxRadiance);
                ping.b[p] = std::min(ping.b[p] * sb, kMaxRadiance);
            }
        });
        if (!demodulated) return cancelled_error();

        // 3. Firefly suppression and noise estimation.
        if (settings_.suppress_fireflies) {
            if (!run([&](uint32_t y0, uint32_t y1) { suppress_fireflies(job, ping, pong, y0, y1); })) {
                return cancelled_error();
            }
            ping.swap(pong);
        }
        bool ok = true;
        with_guides(has_albedo, has_normal, [&](auto albedo, auto normal) {
            ok = run([&](uint32_t y0, uint32_t y1) {
                estimate_variance<albedo(), normal()>(job, ping, guides, pong, y0, y1);
            });
        });
        if (!ok) return cancelled_error();
        ping.swap(pong);

        // 4. The à-trous passes, step 1, 2, 4, ...
        for (uint32_t i = 0; i < iterations; ++i) {
            const uint32_t step = 1u << i;
            with_guides(has_albedo, has_normal, [&](auto albedo, auto normal) {
                ok = run([&](uint32_t y0, uint32_t y1) {
                    atrous_pass<albedo(), normal()>(job, step, ping, guides, pong, y0, y1);
                });
            });
            if (!ok) return cancelled_error();
            ping.swap(pong);
        }

        // 5. Remodulate, undo the exposure and write the output (which may alias an input).
        const float inv_scale = 1.0f / scale;
        parallel_rows(height, threads, [&](uint32_t y0, uint32_t y1) {
            for (uint32_t y = y0; y < y1; ++y) {
                for (uint32_t x = 0; x < width; ++x) {
                    const size_t p = size_t(y) * width + x;
                    float c[3] = {ping.r[p], ping.g[p], ping.b[p]};
                    if (has_albedo) {
                        c[0] *= std::max(guides.ar[p], kDemodulationEps);
                        c[1] *= std::max(guides.ag[p], kDemodulationEps);
                        c[2] *= std::max(guides.ab[p], kDemodulationEps);
                    }
                    for (uint32_t k = 0; k < 3; ++k) {
                        float v = finite_or_zero(c[k] * inv_scale);
                        if (!request.hdr) {
                            v = std::clamp(v, 0.0f, 1.0f);
                            if (linearize) v = base::srgb_from_linear(v);
                        }
                        request.output.store(x, y, k, v);
                    }
                }
            }
        });
        control.report(1.0f);
        return {};
    } catch (const std::bad_alloc&) {
        return make_error(ErrorCode::kInternal, "atrous: out of memory for a " + std::to_string(request.color.width) +
                                                    "x" + std::to_string(request.color.height) + " image");
    } catch (const std::exception& e) {
        return exception_error("atrous", &e);
    }
}

Result<AtrousSettings> atrous_settings(const DenoiseBackendOptions& options) {
    HIMALAYA_TRY(validate_backend_options(options));
    auto quality = parse_denoise_quality(options.quality);
    if (!quality) return quality.error();
    AtrousSettings settings;
    settings.threads = options.threads;
    settings.iterations = *quality == DenoiseQuality::kFast ? 4 : 5;
    return settings;
}

Result<std::unique_ptr<DenoiseBackend>> create_atrous_backend(const DenoiseBackendOptions& options) {
    auto settings = atrous_settings(options);
    if (!settings) return settings.error();
    return std::unique_ptr<DenoiseBackend>(std::make_unique<AtrousBackend>(*settings));
}

}  // namespace himalaya::denoise
