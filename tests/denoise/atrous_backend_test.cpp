// The atrous backend on a synthetic Monte-Carlo-like scene: quality gain, edge preservation,
// NaN/Inf sanitising, determinism over thread counts, cancellation, aliasing and view formats.
#include <himalaya/base/half.h>
#include <himalaya/base/image_metrics.h>
#include <himalaya/denoise/atrous_backend.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <vector>

namespace himalaya::denoise {
using namespace himalaya::base;  // NOLINT(google-build-using-namespace): test code
namespace {

constexpr uint32_t kWidth = 96;
constexpr uint32_t kHeight = 64;
constexpr uint32_t kEdgeX = 48;   // albedo edge: red-ish material left, blue-ish right
constexpr uint32_t kFloorY = 44;  // geometric edge: wall above, floor below

// A small, portable random generator (PCG32), so the scene is the same with every standard library.
class Pcg32 {
public:
    explicit Pcg32(uint64_t seed) : state_(seed * 6364136223846793005ull + 1442695040888963407ull) {}
    uint32_t next() {
        const uint64_t old = state_;
        state_ = old * 6364136223846793005ull + 1442695040888963407ull;
        const uint32_t xorshifted = uint32_t(((old >> 18u) ^ old) >> 27u);
        const uint32_t rot = uint32_t(old >> 59u);
        return (xorshifted >> rot) | (xorshifted << ((32u - rot) & 31u));
    }
    float uniform() { return float(next() >> 8) * (1.0f / 16777216.0f); }  // [0, 1)

private:
    uint64_t state_;
};

// Clean radiance = albedo x smooth irradiance; noisy = mean of 4 samples, each the clean value
// times an exponential variate (mean 1), plus rare fireflies of 40x. Aux images are clean.
struct Scene {
    HostImage clean{kWidth, kHeight, 3};
    HostImage noisy{kWidth, kHeight, 3};
    HostImage albedo{kWidth, kHeight, 3};
    HostImage normal{kWidth, kHeight, 3};
};

Scene make_scene(uint64_t seed = 7) {
    Scene s;
    Pcg32 rng(seed);
    for (uint32_t y = 0; y < kHeight; ++y) {
        for (uint32_t x = 0; x < kWidth; ++x) {
            const bool floor = y >= kFloorY;
            const float a[3] = {x < kEdgeX ? 0.8f : 0.15f, x < kEdgeX ? 0.35f : 0.3f, x < kEdgeX ? 0.2f : 0.85f};
            const float n[3] = {0.0f, floor ? 1.0f : 0.0f, floor ? 0.0f : 1.0f};
            // The light is brighter left of the material edge (a shadow boundary along it), so
            // blur across the edge would show even after albedo demodulation. It varies smoothly
            // along y only: a ramp across the edge would bias any one-sided kernel there.
            const float irradiance =
                (floor ? 0.6f : 1.0f) * (x < kEdgeX ? 1.5f : 0.6f) * (0.5f + 1.0f * float(y) / kHeight);
            float factor = 0.0f;
            for (int i = 0; i < 4; ++i) factor += -std::log(1.0f - rng.uniform());
            factor *= 0.25f;
            if (rng.uniform() < 0.004f) factor += 40.0f;  // a firefly
            for (uint32_t c = 0; c < 3; ++c) {
                s.albedo.at(x, y, c) = a[c];
                s.normal.at(x, y, c) = n[c];
                s.clean.at(x, y, c) = a[c] * irradiance;
                s.noisy.at(x, y, c) = a[c] * irradiance * factor;
            }
        }
    }
    return s;
}

HostImageView view_of(HostImage& image) {
    EXPECT_EQ(image.channels, 3u);
    return HostImageView{image.pixels.data(), PixelFormat::kFloat3, image.width, image.height, 0, 0};
}

enum class Aux { kNone, kAlbedo, kAlbedoNormal };

HostImage run_atrous(Scene& s, Aux aux, AtrousSettings settings = {}) {
    HostImage out(kWidth, kHeight, 3);
    DenoiseRequest r;
    r.color = view_of(s.noisy);
    if (aux != Aux::kNone) r.albedo = view_of(s.albedo);
    if (aux == Aux::kAlbedoNormal) r.normal = view_of(s.normal);
    r.output = view_of(out);
    AtrousBackend backend(settings);
    const Status st = backend.denoise(r, {});
    EXPECT_TRUE(st) << st.error().message;
    return out;
}

TEST(AtrousBackend, BeatsTheNoisyInputByAWideMargin) {
    Scene s = make_scene();
    const ImageQuality noisy = measure_quality(s.noisy, s.clean);
    const struct {
        Aux aux;
        const char* name;
        double min_gain_db;
    } cases[] = {{Aux::kAlbedoNormal, "color+albedo+normal", 6.0},
                 {Aux::kAlbedo, "color+albedo", 6.0},
                 {Aux::kNone, "color", 4.0}};
    for (const auto& c : cases) {
        const HostImage filtered = run_atrous(s, c.aux);
        const ImageQuality q = measure_quality(filtered, s.clean);
        std::printf("[atrous] %-20s PSNR %.2f -> %.2f dB, SSIM %.4f -> %.4f, relMSE %.4f -> %.4f\n", c.name, noisy.psnr,
                    q.psnr, noisy.ssim, q.ssim, noisy.relative_mse, q.relative_mse);
        EXPECT_GT(q.psnr, noisy.psnr + c.min_gain_db) << c.name;
        EXPECT_GT(q.ssim, noisy.ssim + 0.2) << c.name;
        EXPECT_LT(q.relative_mse, noisy.relative_mse * 0.25) << c.name;
    }
}

// Mean signed display error of one column over the wall rows.
double column_bias(const HostImage& filtered, const HostImage& clean, uint32_t x, uint32_t c) {
    double sum = 0.0;
    for (uint32_t y = 0; y < kFloorY - 3; ++y) sum += filtered.at(x, y, c) - clean.at(x, y, c);
    return sum / double(kFloorY - 3);
}

// How much the three columns on each side of the albedo edge are biased beyond the columns 8..15
// pixels away on the same side, worst over columns and channels, averaged over a few noise seeds.
// Residual noise and the filter's small overall bias cancel; blur across the edge does not.
double edge_bias(AtrousSettings settings) {
    constexpr uint64_t kSeeds = 4;
    double excess[6][3] = {};
    for (uint64_t seed = 1; seed <= kSeeds; ++seed) {
        Scene s = make_scene(seed);
        const HostImage filtered = display_transform(run_atrous(s, Aux::kAlbedoNormal, settings));
        const HostImage clean = display_transform(s.clean);
        for (uint32_t c = 0; c < 3; ++c) {
            double interior[2] = {0.0, 0.0};  // left, right
            for (uint32_t d = 8; d < 16; ++d) {
                interior[0] += column_bias(filtered, clean, kEdgeX - 1 - d, c) / 8.0;
                interior[1] += column_bias(filtered, clean, kEdgeX + d, c) / 8.0;
            }
            for (uint32_t i = 0; i < 6; ++i) {
                const uint32_t x = kEdgeX - 3 + i;
                excess[i][c] += (column_bias(filtered, clean, x, c) - interior[x < kEdgeX ? 0 : 1]) / kSeeds;
            }
        }
    }
    double worst = 0.0;
    for (auto& column : excess) {
        for (double e : column) worst = std::max(worst, std::abs(e));
    }
    return worst;
}

TEST(AtrousBackend, DoesNotBleedAcrossAnAlbedoEdge) {
    const double bias = edge_bias({});
    // The same measure on a filter without edge stopping shows the blur it would catch.
    AtrousSettings blind;
    blind.sigma_albedo = 1e3f;
    blind.sigma_luminance = 1e6f;
    const double blind_bias = edge_bias(blind);
    std::printf("[atrous] excess column bias at the albedo edge: %.4f (no edge stopping: %.4f)\n", bias, blind_bias);
    EXPECT_LT(bias, 0.01);
    EXPECT_GT(blind_bias, 0.05);
}

TEST(AtrousBackend, FlatImageStaysFlat) {
    HostImage flat(kWidth, kHeight, 3, 0.37f);
    HostImage out(kWidth, kHeight, 3);
    DenoiseRequest r;
    r.color = view_of(flat);
    r.output = view_of(out);
    AtrousBackend backend;
    ASSERT_TRUE(backend.denoise(r, {}));
    for (float v : out.pixels) EXPECT_NEAR(v, 0.37f, 1e-5f);
}

TEST(AtrousBackend, SanitizesNanAndInf) {
    Scene s = make_scene();
    const float bad[] = {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                         -std::numeric_limits<float>::infinity(), std::numeric_limits<float>::max()};
    for (uint32_t i = 0; i < 60; ++i) {
        const uint32_t x = (i * 37) % kWidth, y = (i * 23) % kHeight;
        s.noisy.at(x, y, i % 3) = bad[i % 4];
        if (i % 4 == 0) s.albedo.at(x, y, 0) = bad[(i / 4) % 4];
        if (i % 5 == 0) s.normal.at(x, y, 1) = bad[(i / 5) % 4];
    }
    const HostImage filtered = run_atrous(s, Aux::kAlbedoNormal);
    for (float v : filtered.pixels) ASSERT_TRUE(std::isfinite(v));
    EXPECT_GT(measure_quality(filtered, s.clean).psnr, measure_quality(s.noisy, s.clean).psnr + 6.0);
}

TEST(AtrousBackend, DeterministicForAnyThreadCount) {
    Scene s = make_scene();
    AtrousSettings settings;
    settings.threads = 1;
    const HostImage reference = run_atrous(s, Aux::kAlbedoNormal, settings);
    for (uint32_t threads : {2u, 3u, 7u, 0u}) {
        settings.threads = threads;
        const HostImage other = run_atrous(s, Aux::kAlbedoNormal, settings);
        EXPECT_EQ(std::memcmp(reference.pixels.data(), other.pixels.data(), reference.pixels.size() * sizeof(float)), 0)
            << threads << " threads";
    }
}

TEST(AtrousBackend, CancelBeforeAndWhileRunning) {
    Scene s = make_scene();
    HostImage out(kWidth, kHeight, 3, -5.0f);
    DenoiseRequest r;
    r.color = view_of(s.noisy);
    r.albedo = view_of(s.albedo);
    r.normal = view_of(s.normal);
    r.output = view_of(out);
    AtrousBackend backend;

    std::atomic<bool> cancel{true};
    DenoiseControl control;
    control.cancel = &cancel;
    Status st = backend.denoise(r, control);
    ASSERT_FALSE(st);
    EXPECT_EQ(st.error().code, ErrorCode::kCancelled);

    cancel = false;
    int reports = 0;
    control.progress = [&](float) {
        ++reports;
        if (reports == 3) cancel = true;  // mid-way through the passes
    };
    st = backend.denoise(r, control);
    ASSERT_FALSE(st);
    EXPECT_EQ(st.error().code, ErrorCode::kCancelled);
    EXPECT_EQ(reports, 3);
    for (float v : out.pixels) ASSERT_EQ(v, -5.0f) << "a cancelled job leaves the output untouched";

    // Uncancelled: progress is monotonic and ends at 1.
    cancel = false;
    std::vector<float> progress;
    control.progress = [&](float f) { progress.push_back(f); };
    ASSERT_TRUE(backend.denoise(r, control));
    ASSERT_FALSE(progress.empty());
    for (size_t i = 1; i < progress.size(); ++i) EXPECT_GE(progress[i], progress[i - 1]);
    EXPECT_EQ(progress.back(), 1.0f);
}

TEST(AtrousBackend, OutputMayAliasColor) {
    Scene s = make_scene();
    const HostImage expected = run_atrous(s, Aux::kAlbedoNormal);
    DenoiseRequest r;
    r.color = view_of(s.noisy);
    r.albedo = view_of(s.albedo);
    r.normal = view_of(s.normal);
    r.output = r.color;
    AtrousBackend backend;
    ASSERT_TRUE(backend.denoise(r, {}));
    EXPECT_EQ(std::memcmp(expected.pixels.data(), s.noisy.pixels.data(), expected.pixels.size() * sizeof(float)), 0);
}

// Packs an RGB image into a strided buffer of the given format.
std::vector<unsigned char> pack(const HostImage& image, PixelFormat format, size_t row_padding, HostImageView* view) {
    const size_t ps = pixel_format_size(format);
    const size_t rs = ps * image.width + row_padding;
    std::vector<unsigned char> bytes(rs * image.height, 0xcd);
    *view = HostImageView{bytes.data(), format, image.width, image.height, ps, rs};
    for (uint32_t y = 0; y < image.height; ++y) {
        for (uint32_t x = 0; x < image.width; ++x) {
            for (uint32_t c = 0; c < 3; ++c) view->store(x, y, c, image.at(x, y, c));
        }
    }
    return bytes;
}

TEST(AtrousBackend, ReadsAndWritesEveryViewFormat) {
    Scene s = make_scene();
    const HostImage expected = run_atrous(s, Aux::kAlbedoNormal);
    DenoiseRequest r;
    auto color = pack(s.noisy, PixelFormat::kFloat4, 0, &r.color);      // RGBA32F, 16 B pixels
    auto albedo = pack(s.albedo, PixelFormat::kHalf4, 0, &r.albedo);    // RGBA16F, 8 B pixels
    auto normal = pack(s.normal, PixelFormat::kFloat3, 20, &r.normal);  // RGB32F, padded rows
    HostImage zero(kWidth, kHeight, 3);
    auto output = pack(zero, PixelFormat::kHalf4, 16, &r.output);  // RGBA16F, padded rows
    AtrousBackend backend;
    const Status st = backend.denoise(r, {});
    ASSERT_TRUE(st) << st.error().message;
    HostImage got(kWidth, kHeight, 3);
    for (uint32_t y = 0; y < kHeight; ++y) {
        for (uint32_t x = 0; x < kWidth; ++x) {
            for (uint32_t c = 0; c < 3; ++c) got.at(x, y, c) = r.output.load(x, y, c);
            uint16_t alpha;
            std::memcpy(&alpha, output.data() + y * r.output.row_stride + size_t(x) * 8 + 6, 2);
            EXPECT_EQ(half_to_float(alpha), 1.0f);
        }
    }
    // Only half-precision rounding of albedo and output separates the two runs.
    EXPECT_GT(psnr(display_transform(got), display_transform(expected)), 45.0);
}

TEST(AtrousBackend, RejectsInvalidRequestsAndReportsItself) {
    Scene s = make_scene();
    HostImage small(8, 8, 3);
    DenoiseRequest r;
    r.color = view_of(s.noisy);
    r.output = view_of(small);
    AtrousBackend backend;
    const Status st = backend.denoise(r, {});
    ASSERT_FALSE(st);
    EXPECT_EQ(st.error().code, ErrorCode::kInvalidArgument);
    EXPECT_EQ(st.error().message, "output is 8x8 but color is 96x64");
    EXPECT_EQ(backend.name(), "atrous");
    EXPECT_GT(backend.flops(kWidth, kHeight), 0.0);

    DenoiseBackendOptions options;
    options.quality = "fast";
    options.threads = 3;
    auto fast = create_atrous_backend(options);
    ASSERT_TRUE(fast);
    const auto* atrous = dynamic_cast<const AtrousBackend*>(fast->get());
    ASSERT_NE(atrous, nullptr);
    EXPECT_EQ(atrous->settings().iterations, 4u);
    EXPECT_EQ(atrous->settings().threads, 3u);
}

}  // namespace
}  // namespace himalaya::denoise
