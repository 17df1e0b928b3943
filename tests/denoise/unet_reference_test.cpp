// The unet backend against an independent PyTorch implementation (tests/unet_reference), plus
// network detection, FLOP counts, weights errors, progress and cancellation.
#include <himalaya/base/host_image.h>
#include <himalaya/denoise/unet/tza.h>
#include <himalaya/denoise/unet/unet_backend.h>
#include <himalaya/denoise/unet/unet_denoiser.h>
#include <himalaya/denoise/unet/unet_synthetic.h>
#include <himalaya/denoise/unet/unet_transforms.h>

#include "support/test_paths.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <random>

namespace himalaya::denoise {
using namespace himalaya::base;  // NOLINT(google-build-using-namespace): test code
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// Layer tables and random weights come from the framework (unet_synthetic.h).
using LayerSpec = UnetLayerShape;

std::vector<LayerSpec> layers_of(std::string_view variant, uint32_t ic) {
    auto layers = unet_layer_shapes(variant, ic);
    EXPECT_TRUE(layers) << layers.error().message;
    return layers ? std::move(*layers) : std::vector<LayerSpec>{};
}

std::vector<LayerSpec> unet(uint32_t ic) {
    return layers_of("unet", ic);
}
std::vector<LayerSpec> unet_small(uint32_t ic) {
    return layers_of("unet_small", ic);
}
std::vector<LayerSpec> unet_large(uint32_t ic) {
    return layers_of("unet_large", ic);
}
std::vector<LayerSpec> unet_xl(uint32_t ic) {
    return layers_of("unet_xl", ic);
}

// `unet` (9 inputs) with enc_conv5b and dec_conv2b narrowed to 90 and 60 channels: the upsampled
// halves of the first and the last concat no longer fill whole 8- or 16-channel blocks.
std::vector<LayerSpec> odd_channel_unet() {
    std::vector<LayerSpec> layers = unet(9);
    for (LayerSpec& l : layers) {
        if (l.name == "enc_conv5b") l.out_channels = 90;
        if (l.name == "dec_conv4a") l.in_channels = 90 + 64;
        if (l.name == "dec_conv2b") l.out_channels = 60;
        if (l.name == "dec_conv1a") l.in_channels = 60 + 9;
    }
    return layers;
}

// Random He-scaled (uniform) weights in PyTorch state_dict order (weight, then bias, per layer).
void write_weights(const std::filesystem::path& path, const std::vector<LayerSpec>& layers, uint32_t seed,
                   TzaDtype dtype = TzaDtype::kFloat16) {
    const Status status = write_unet_weights(path, layers, seed, dtype);
    ASSERT_TRUE(status) << status.error().message;
}

// A host image in any of the four pixel formats, optionally with padded rows.
struct HostImage {
    std::vector<std::byte> bytes;
    HostImageView view;

    HostImage(uint32_t w, uint32_t h, PixelFormat format, size_t row_padding = 0) {
        view.format = format;
        view.width = w;
        view.height = h;
        view.row_stride = pixel_format_size(format) * w + row_padding;
        bytes.resize(view.row_stride * h);
        view.data = bytes.data();
    }
};

std::vector<float> read_floats(const std::filesystem::path& path, size_t count) {
    std::vector<float> v(count);
    std::ifstream f(path, std::ios::binary);
    f.read(reinterpret_cast<char*>(v.data()), std::streamsize(count * sizeof(float)));
    EXPECT_TRUE(f.good()) << path;
    return v;
}

void write_floats(const std::filesystem::path& path, const std::vector<float>& v) {
    std::ofstream f(path, std::ios::binary);
    f.write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * sizeof(float)));
}

// Fills a view with generated pixels (channels 0..2) and returns what the backend will read from it.
std::vector<float> fill(const HostImageView& view, const std::function<float()>& gen) {
    std::vector<float> values(size_t(view.width) * view.height * 3);
    for (uint32_t y = 0; y < view.height; ++y) {
        for (uint32_t x = 0; x < view.width; ++x) {
            for (uint32_t c = 0; c < 3; ++c) {
                view.store(x, y, c, gen());
                values[(size_t(y) * view.width + x) * 3 + c] = view.load(x, y, c);
            }
        }
    }
    return values;
}

struct Case {
    std::vector<LayerSpec> layers;
    uint32_t width = 40, height = 37;
    bool hdr = true;
    bool srgb = false;
    float input_scale = kNaN;
    bool non_finite = false;  // NaN / Inf / negative pixels in every input
    PixelFormat color_format = PixelFormat::kFloat3;
    PixelFormat aux_format = PixelFormat::kFloat3;
    PixelFormat output_format = PixelFormat::kFloat3;
    bool in_place = false;  // output aliases color (color_format must be a float format)
    uint32_t min_tile = 0;
    size_t max_memory_mb = 0;
    size_t expect_tiles = 1;
    uint32_t seed = 1;
    UnetLayout layout = UnetLayout::kAuto;
};

// One case after our backend ran: our output (as read back) and the reference's job arguments.
struct Prepared {
    std::string name;
    Case c;
    std::filesystem::path dir;
    std::vector<float> ours;
    float our_exposure = kNaN;
    std::string job;  // unet_reference.py arguments
};

// Writes random weights and images for `c` under `dir`, runs our backend on them and returns the
// job the PyTorch reference must run on the same files.
Prepared run_ours(const std::string& name, const Case& c, const std::filesystem::path& dir) {
    Prepared p{name, c, dir, {}, kNaN, {}};
    std::filesystem::create_directories(dir);
    const uint32_t ic = c.layers.front().in_channels;
    write_weights(dir / "weights.tza", c.layers, c.seed);
    std::mt19937 rng(std::mt19937::result_type(c.seed) * 7919u);
    std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
    std::normal_distribution<float> normal(0.0f, 1.0f);
    // NaN, -Inf and negatives are common; +Inf is rare, as it dominates its autoexposure bin.
    auto special = [&](float v) {
        if (!c.non_finite) return v;
        const float r = uniform(rng);
        return r < 0.02f ? kNaN : r < 0.00025f + 0.02f ? kInf : r < 0.03f ? -kInf : r < 0.05f ? -v : v;
    };

    HostImage color(c.width, c.height, c.color_format, 20);
    HostImage albedo(c.width, c.height, c.aux_format);
    HostImage normal_image(c.width, c.height, c.aux_format, 8);
    HostImage output(c.width, c.height, c.output_format, 4);
    write_floats(dir / "color.f32", fill(color.view, [&] {
                     return special(c.hdr ? 0.6f * std::exp(1.5f * normal(rng)) : 1.1f * uniform(rng));
                 }));
    p.job = "--weights " + (dir / "weights.tza").string() + " --width " + std::to_string(c.width) + " --height " +
            std::to_string(c.height) + " --color " + (dir / "color.f32").string() + " --output " +
            (dir / "reference.f32").string() + " --exposure-out " + (dir / "exposure.txt").string();
    DenoiseRequest request;
    request.color = color.view;
    request.output = c.in_place ? color.view : output.view;
    request.hdr = c.hdr;
    request.srgb = c.srgb;
    request.input_scale = c.input_scale;
    if (ic >= 6) {
        write_floats(dir / "albedo.f32", fill(albedo.view, [&] { return special(1.1f * uniform(rng) - 0.05f); }));
        request.albedo = albedo.view;
        p.job += " --albedo " + (dir / "albedo.f32").string();
    }
    if (ic == 9) {
        write_floats(dir / "normal.f32", fill(normal_image.view, [&] { return special(2.4f * uniform(rng) - 1.2f); }));
        request.normal = normal_image.view;
        p.job += " --normal " + (dir / "normal.f32").string();
    }
    if (!c.hdr) p.job += " --ldr";
    if (c.srgb) p.job += " --srgb";
    if (!std::isnan(c.input_scale)) p.job += " --input-scale " + std::to_string(c.input_scale);
    if (c.hdr && std::isnan(c.input_scale)) p.our_exposure = autoexposure(color.view);

    UnetDenoiserOptions options;
    options.weights = dir / "weights.tza";
    options.threads = 2;
    options.min_tile = c.min_tile;
    options.max_memory_mb = c.max_memory_mb;
    options.layout = c.layout;
    auto denoiser = UnetDenoiser::create(options);
    if (!denoiser) {
        ADD_FAILURE() << denoiser.error().message;
        return p;
    }
    const Status status = (*denoiser)->denoise(request, {});
    if (!status) {
        ADD_FAILURE() << status.error().message;
        return p;
    }
    EXPECT_EQ((*denoiser)->last_tile_count(), c.expect_tiles);
    p.ours.resize(size_t(c.width) * c.height * 3);
    for (uint32_t y = 0; y < c.height; ++y) {
        for (uint32_t x = 0; x < c.width; ++x) {
            for (uint32_t ch = 0; ch < 3; ++ch) {
                p.ours[(size_t(y) * c.width + x) * 3 + ch] = request.output.load(x, y, ch);
            }
        }
    }
    write_floats(dir / "ours.f32", p.ours);  // kept for inspection next to reference.f32
    return p;
}

// Compares our output with the reference's in the encoded (PU, sRGB or linear) domain.
void check(const Prepared& p) {
    SCOPED_TRACE(p.name);
    const Case& c = p.c;
    ASSERT_FALSE(p.ours.empty());
    const std::vector<float> reference = read_floats(p.dir / "reference.f32", p.ours.size());
    float scale = 0.0f;
    std::ifstream(p.dir / "exposure.txt") >> scale;
    if (!std::isnan(p.our_exposure)) {
        EXPECT_NEAR(p.our_exposure, scale, 1e-6f * scale);
    }
    // The transform the network input gets, with the reference's scale.
    ColorTransform t;
    t.hdr = c.hdr;
    t.transfer = c.hdr ? UnetTransfer::kPu : c.srgb ? UnetTransfer::kLinear : UnetTransfer::kSrgb;
    t.input_scale = scale;
    double worst = 0.0;
    size_t bad = 0;
    for (size_t i = 0; i < p.ours.size(); ++i) {
        const float ours = p.ours[i];
        const float theirs = reference[i];
        const size_t x = i / 3 % c.width;
        const size_t y = i / 3 / c.width;
        if (!std::isfinite(theirs)) {  // an enormous output divided by a tiny exposure
            EXPECT_EQ(ours, theirs) << x << "," << y;
            continue;
        }
        ASSERT_TRUE(std::isfinite(ours)) << x << "," << y;
        const double a = t.encode(ours);
        const double e = t.encode(theirs);
        // Relative above 0.1, absolute 1e-5 below: fp32 sums over ~1000 products per conv leave
        // ~3e-6 of noise (PyTorch's fp32 result is as far from a float64 run).
        const double rel = std::abs(a - e) / std::max(std::abs(e), 0.1);
        worst = std::max(worst, rel);
        if (rel > 1e-4 && bad++ < 5) {
            ADD_FAILURE() << "pixel " << x << "," << y << " ch " << i % 3 << ": ours " << a << " reference " << e;
        }
    }
    EXPECT_EQ(bad, 0u);
    std::cout << "[ info ] " << p.name << ": worst relative error in the encoded domain " << worst << "\n";
}

// ---------------------------------------------------------------------------------------------
// Network detection and counts

struct Counts {
    uint64_t params;
    double macs;
};

Counts counts(const UnetNetwork& n) {
    uint64_t params = 0;
    for (const UnetConv& c : n.convs()) params += c.weights.size() + c.bias.size();
    return {params, n.macs_per_pixel()};
}

TEST(UnetNetwork, DetectsModelsAndMatchesOidnCounts) {
    const auto dir = test::output_dir();
    struct Known {
        const char* name;
        std::vector<LayerSpec> layers;
        uint64_t params;
        double macs;
        uint64_t file_size;  // fp16 file size of OIDN's shipped weights (0: none ship)
        uint32_t field;
    };
    const Known known[] = {
        {"unet", unet(9), 919811, 125406, 1841160, 174},
        {"unet", unet(6), 917219, 122814, 1835976, 174},
        {"unet", unet(3), 914627, 120222, 1830792, 174},
        {"unet_small", unet_small(9), 320035, 62136, 641480, 174},
        {"unet_small", unet_small(6), 0, 0, 638024, 174},
        {"unet_small", unet_small(3), 0, 0, 634568, 174},
        {"unet_large", unet_large(9), 3848387, 312192, 7698439, 202},
        {"unet_large", unet_large(3), 0, 0, 7684615, 202},
        {"unet_xl", unet_xl(9), 7744611, 630432, 0, 202},
    };
    for (const Known& k : known) {
        SCOPED_TRACE(std::string(k.name) + " " + std::to_string(k.layers.front().in_channels));
        const auto path = dir / "w.tza";
        write_weights(path, k.layers, 3);
        if (k.file_size) {
            EXPECT_EQ(std::filesystem::file_size(path), k.file_size);
        }
        auto net = UnetNetwork::load(path);
        ASSERT_TRUE(net) << net.error().message;
        EXPECT_EQ(net->model_name(), k.name);
        EXPECT_EQ(net->input_channels(), k.layers.front().in_channels);
        EXPECT_EQ(net->receptive_field(), k.field);
        EXPECT_EQ(net->tile_overlap(), k.field == 174 ? 96u : 112u);
        if (k.params) {
            EXPECT_EQ(counts(*net).params, k.params);
            EXPECT_EQ(counts(*net).macs, k.macs);
        }
    }
    // OIDN 1.4 stored fp32 weights.
    write_weights(dir / "fp32.tza", unet(9), 3, TzaDtype::kFloat32);
    EXPECT_EQ(std::filesystem::file_size(dir / "fp32.tza"), 3680648u);
    auto fp32 = UnetNetwork::load(dir / "fp32.tza");
    ASSERT_TRUE(fp32) << fp32.error().message;
    EXPECT_EQ(fp32->flops(512, 512), 250812.0 * 512 * 512);
}

TEST(UnetNetwork, RejectsMismatchedWeights) {
    const auto dir = test::output_dir();
    auto expect_error = [&](const std::vector<LayerSpec>& layers, const std::string& needle) {
        write_weights(dir / "w.tza", layers, 1);
        auto net = UnetNetwork::load(dir / "w.tza");
        ASSERT_FALSE(net);
        EXPECT_EQ(net.error().code, ErrorCode::kFormatError);
        EXPECT_NE(net.error().message.find(needle), std::string::npos) << net.error().message;
    };
    auto layers = unet(9);
    layers.erase(layers.begin() + 5);  // no enc_conv5a
    expect_error(layers, "missing tensor 'enc_conv5a.weight'");
    layers = unet(9);
    layers[13].in_channels = 64 + 6;  // dec_conv1a skip does not match the 9-channel input
    expect_error(layers, "'dec_conv1a.weight' has 70 input channels but 73 reach it");
    layers = unet(9);
    layers.back().out_channels = 4;
    layers.back().name = "dec_conv0";
    expect_error(layers, "3");
    layers = unet(4);
    expect_error(layers, "4 input channels");
    const std::vector<float> v = {1.0f};
    const TzaWriteTensor other[] = {{"something", {1}, "x", TzaDtype::kFloat32, v}};
    ASSERT_TRUE(write_tza(dir / "w.tza", other));
    auto net = UnetNetwork::load(dir / "w.tza");
    ASSERT_FALSE(net);
    EXPECT_NE(net.error().message.find("enc_conv0.weight"), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Against the PyTorch reference (one interpreter start for every case: importing torch is slow)

std::vector<std::pair<std::string, Case>> reference_cases() {
    std::vector<std::pair<std::string, Case>> cases;
    Case c;
    c.layers = unet(9);
    c.color_format = PixelFormat::kFloat4;
    c.aux_format = PixelFormat::kHalf4;
    c.output_format = PixelFormat::kFloat4;
    cases.emplace_back("unet9_hdr_autoexposure", c);

    c = Case{};
    c.layers = unet(6);
    c.width = 37;
    c.height = 41;
    c.input_scale = 0.37f;
    c.color_format = PixelFormat::kHalf3;
    c.seed = 2;
    cases.emplace_back("unet6_hdr_input_scale_odd_size", c);

    c = Case{};
    c.layers = unet(3);
    c.width = 33;
    c.height = 29;
    c.seed = 3;
    cases.emplace_back("unet3_hdr", c);

    c = Case{};
    c.layers = unet(9);
    c.width = 45;
    c.height = 39;
    c.non_finite = true;
    c.seed = 4;
    cases.emplace_back("non_finite_inputs", c);

    c = Case{};
    c.layers = unet(9);
    c.hdr = false;
    c.seed = 5;
    cases.emplace_back("ldr_srgb_transfer", c);

    c = Case{};
    c.layers = unet_small(3);
    c.hdr = false;
    c.srgb = true;
    c.non_finite = true;
    c.seed = 6;
    cases.emplace_back("ldr_already_srgb_encoded", c);

    c = Case{};
    c.layers = unet_large(3);
    c.width = 35;
    c.height = 18;
    c.seed = 7;
    cases.emplace_back("unet_large", c);

    // A 1 MiB budget never fits, so tiles shrink to the (lowered) minimum: 4 tiles of 224 x 48.
    c = Case{};
    c.layers = unet(9);
    c.width = 300;
    c.height = 45;
    c.min_tile = 224;
    c.max_memory_mb = 1;
    c.expect_tiles = 4;
    c.seed = 8;
    cases.emplace_back("tiled_row_memory_cap", c);

    // 2 x 2 tiles, output written over the color input, NaN / Inf everywhere.
    c = Case{};
    c.layers = unet_small(9);
    c.width = 250;
    c.height = 231;
    c.min_tile = 224;
    c.max_memory_mb = 1;
    c.expect_tiles = 4;
    c.non_finite = true;
    c.color_format = PixelFormat::kFloat4;
    c.in_place = true;
    c.seed = 9;
    cases.emplace_back("tiled_grid_in_place_non_finite", c);

    // Channel counts that do not fill whole layout blocks: in the blocked layout two of the four
    // concats run as oneDNN steps, the other two in place (UnetEngine.ConcatsRunInPlaceWhereBlocksAllow).
    c = Case{};
    c.layers = odd_channel_unet();
    c.layout = UnetLayout::kBlocked;
    c.width = 50;
    c.height = 35;
    c.seed = 10;
    cases.emplace_back("odd_channel_counts", c);

    // Large enough (400 x 336 tensor rows) for the transforms to split into pieces on 2 threads.
    c = Case{};
    c.layers = unet_small(9);
    c.width = 400;
    c.height = 330;
    c.non_finite = true;
    c.color_format = PixelFormat::kHalf4;
    c.seed = 11;
    cases.emplace_back("threaded_transforms", c);

    // OIDN's unet with every concat in place (the blocked layout; oneDNN's choice on AVX2 hosts).
    c = Case{};
    c.layers = unet(9);
    c.width = 51;
    c.height = 34;
    c.layout = UnetLayout::kBlocked;
    c.seed = 12;
    cases.emplace_back("blocked_layout", c);
    return cases;
}

TEST(UnetReference, MatchesPyTorch) {
    const auto root = test::output_dir();
    std::vector<Prepared> prepared;
    std::ofstream jobs(root / "jobs.txt");
    for (const auto& [name, c] : reference_cases()) {
        prepared.push_back(run_ours(name, c, root / name));
        jobs << prepared.back().job << "\n";
    }
    jobs.close();
    const std::string command = "/usr/bin/python3 " + std::string(HIMALAYA_SOURCE_DIR) +
                                "/tests/unet_reference/unet_reference.py --threads 2 --jobs " +
                                (root / "jobs.txt").string();
    std::string log;
    ASSERT_EQ(test::run_command(command, &log), 0) << command << "\n" << log;
    for (const Prepared& p : prepared) check(p);
}

// ---------------------------------------------------------------------------------------------
// Engine plan: concats in place, step timings

std::vector<std::string> step_labels(const std::vector<LayerSpec>& layers, const std::filesystem::path& path,
                                     UnetLayout layout) {
    write_weights(path, layers, 3);
    auto net = UnetNetwork::load(path);
    EXPECT_TRUE(net);
    if (!net) return {};
    auto engine = UnetEngine::create(std::make_shared<const UnetNetwork>(std::move(*net)), 64, 48, layout);
    EXPECT_TRUE(engine);
    if (!engine) return {};
    std::fill((*engine)->input().begin(), (*engine)->input().end(), 0.5f);
    EXPECT_TRUE((*engine)->run({}));
    std::vector<std::string> labels;
    for (const UnetStepTiming& t : (*engine)->step_timings()) {
        EXPECT_GE(t.seconds, 0.0);
        labels.push_back(t.label);
    }
    return labels;
}

// OIDN's networks concatenate tensors whose channels fill whole layout blocks: in the blocked
// layout every concat is free (its inputs are written side by side), so no concat step runs;
// custom channel counts that do not fill them fall back to oneDNN's concat for those levels only.
// With oneDNN's own choice (kAuto) the concats are free where it picks a blocked layout (AVX2) and
// run where it does not (NHWC on some AVX-512 hosts). Every conv is a step, in program order.
TEST(UnetEngine, ConcatsRunInPlaceWhereBlocksAllow) {
    const auto dir = test::output_dir();
    for (const auto& [name, layers] :
         {std::pair{"unet", unet(9)}, std::pair{"unet_small", unet_small(3)}, std::pair{"unet_large", unet_large(6)}}) {
        const auto path = dir / (std::string(name) + ".tza");
        const std::vector<std::string> labels = step_labels(layers, path, UnetLayout::kBlocked);
        EXPECT_EQ(std::count(labels.begin(), labels.end(), "concat"), 0) << name;
        const std::vector<std::string> chosen = step_labels(layers, path, UnetLayout::kAuto);
        const auto concats = std::count(chosen.begin(), chosen.end(), "concat");
        EXPECT_LE(concats, 4) << name;  // oneDNN's layouts decide which of the 4 run in place
        for (const std::vector<std::string>* run : {&labels, &chosen}) {
            std::vector<std::string> convs;
            for (const std::string& l : *run) {
                if (l != "pool" && l != "upsample" && l != "reorder" && l != "concat") convs.push_back(l);
            }
            ASSERT_EQ(convs.size(), layers.size()) << name;
            for (size_t i = 0; i < layers.size(); ++i) EXPECT_EQ(convs[i], layers[i].name) << name;
        }
    }
    const std::vector<std::string> odd = step_labels(odd_channel_unet(), dir / "odd.tza", UnetLayout::kBlocked);
    EXPECT_EQ(std::count(odd.begin(), odd.end(), "concat"), 2);
}

// The backend's timings: input encoding, every engine step summed over the tiles, output decoding.
TEST(UnetEngine, BackendTimingsCoverEveryStepAndTile) {
    const auto dir = test::output_dir();
    write_weights(dir / "w.tza", unet_small(3), 4);
    UnetDenoiserOptions options;
    options.weights = dir / "w.tza";
    options.min_tile = 224;
    options.max_memory_mb = 1;  // 4 tiles
    auto denoiser = UnetDenoiser::create(options);
    ASSERT_TRUE(denoiser);
    EXPECT_TRUE((*denoiser)->last_timings().empty());
    HostImage color(250, 231, PixelFormat::kFloat3), out(250, 231, PixelFormat::kFloat3);
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    (void)fill(color.view, [&] { return u(rng); });
    DenoiseRequest request;
    request.color = color.view;
    request.output = out.view;
    ASSERT_TRUE((*denoiser)->denoise(request, {}));
    ASSERT_EQ((*denoiser)->last_tile_count(), 4u);
    const std::vector<UnetStepTiming>& t = (*denoiser)->last_timings();
    ASSERT_GE(t.size(), 3u);
    EXPECT_EQ(t.front().label, "input");
    EXPECT_EQ(t.back().label, "output");
    double flops = 0.0;
    for (const UnetStepTiming& s : t) {
        EXPECT_GT(s.seconds, 0.0) << s.label;
        flops += s.flops;
    }
    EXPECT_DOUBLE_EQ(flops, (*denoiser)->flops(250, 231));
}

// ---------------------------------------------------------------------------------------------
// Backend creation, weights errors, progress and cancellation

struct Job {
    HostImage color;
    HostImage albedo;
    HostImage normal;
    HostImage output;
    DenoiseRequest request;

    explicit Job(uint32_t channels, uint32_t w = 64, uint32_t h = 48)
        : color(w, h, PixelFormat::kFloat4),
          albedo(w, h, PixelFormat::kFloat4),
          normal(w, h, PixelFormat::kFloat4),
          output(w, h, PixelFormat::kFloat4) {
        std::mt19937 rng(11);
        std::uniform_real_distribution<float> u(0.0f, 1.0f);
        (void)fill(color.view, [&] { return u(rng); });
        (void)fill(albedo.view, [&] { return u(rng); });
        (void)fill(normal.view, [&] { return 2.0f * u(rng) - 1.0f; });
        request.color = color.view;
        request.output = output.view;
        if (channels >= 6) request.albedo = albedo.view;
        if (channels == 9) request.normal = normal.view;
    }
};

class ScopedEnv {
public:
    ScopedEnv(const char* name, const std::string& value) : name_(name) {
        if (const char* old = std::getenv(name)) old_ = old;
        ::setenv(name, value.c_str(), 1);
        if (value.empty()) ::unsetenv(name);
    }
    ~ScopedEnv() {
        if (old_) {
            ::setenv(name_, old_->c_str(), 1);
        } else {
            ::unsetenv(name_);
        }
    }

private:
    const char* name_;
    std::optional<std::string> old_;
};

TEST(UnetBackend, DefaultWeightLocationsInOrder) {
    const std::filesystem::path env_weights = test::output_dir() / "env.tza";
    ScopedEnv env("HIMALAYA_WEIGHTS", env_weights.string());
    const auto places = default_weight_locations();
    ASSERT_GE(places.size(), 4u);
    EXPECT_EQ(places[0], env_weights);
    const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe");
    EXPECT_EQ(places[1], exe.parent_path() / "weights");
    EXPECT_EQ(places.back(), std::filesystem::path(HIMALAYA_SOURCE_DIR) / "weights");
    // HIMALAYA_WEIGHTS naming nothing is an error that says so, not a quiet fallback to the shipped weights.
    auto wrong = find_default_weights();
    ASSERT_FALSE(wrong);
    EXPECT_EQ(wrong.error().code, ErrorCode::kNotFound);
    EXPECT_NE(wrong.error().message.find("HIMALAYA_WEIGHTS is '" + env_weights.string() + "', which does not exist"),
              std::string::npos)
        << wrong.error().message;
    // Without HIMALAYA_WEIGHTS the shipped folder is found (the source tree's, for this build), or,
    // where no weights exist, the error lists every place looked in.
    ScopedEnv unset("HIMALAYA_WEIGHTS", "");
    auto found = find_default_weights();
    if (std::filesystem::exists(std::filesystem::path(HIMALAYA_SOURCE_DIR) / "weights")) {
        ASSERT_TRUE(found) << found.error().message;
    } else {
        ASSERT_FALSE(found);
        EXPECT_EQ(found.error().code, ErrorCode::kNotFound);
        EXPECT_NE(found.error().message.find((exe.parent_path() / "weights").string()), std::string::npos);
        EXPECT_NE(found.error().message.find("HIMALAYA_WEIGHTS"), std::string::npos) << found.error().message;
        EXPECT_NE(found.error().message.find("--weights"), std::string::npos) << found.error().message;
    }
}

TEST(UnetBackend, MissingWeightsSayWhatWasLookedFor) {
    DenoiseBackendOptions options;
    options.name = "unet";
    options.weights = (test::output_dir() / "nowhere.tza").string();
    auto backend = create_unet_backend(options);
    ASSERT_FALSE(backend);
    EXPECT_EQ(backend.error().code, ErrorCode::kNotFound);
    EXPECT_NE(backend.error().message.find("nowhere.tza"), std::string::npos) << backend.error().message;
}

TEST(UnetBackend, WeightsFromEnvironmentAndFolder) {
    const auto dir = test::output_dir();
    write_weights(dir / "rt_hdr_alb_nrm_small.tza", unet_small(9), 5);
    {
        ScopedEnv env("HIMALAYA_WEIGHTS", (dir / "rt_hdr_alb_nrm_small.tza").string());
        auto backend = create_unet_backend(DenoiseBackendOptions{"unet", "", "high", 2, 0});
        ASSERT_TRUE(backend) << backend.error().message;
        EXPECT_EQ((*backend)->name(), "unet");
        EXPECT_EQ((*backend)->flops(512, 512), 124272.0 * 512 * 512);
    }
    // A folder: "fast" finds the _small file for noisy albedo + normal; "high" with clean aux does not.
    auto fast = create_unet_backend(DenoiseBackendOptions{"unet", dir.string(), "fast", 2, 0});
    ASSERT_TRUE(fast) << fast.error().message;
    EXPECT_EQ((*fast)->flops(64, 48), 0.0);  // nothing chosen yet
    Job job(9);
    job.request.clean_aux = false;
    const Status ok = (*fast)->denoise(job.request, {});
    ASSERT_TRUE(ok) << ok.error().message;
    EXPECT_EQ((*fast)->flops(64, 48), 124272.0 * 64 * 48);

    auto high = create_unet_backend(DenoiseBackendOptions{"unet", dir.string(), "high", 2, 0});
    ASSERT_TRUE(high);
    job.request.clean_aux = true;
    const Status missing = (*high)->denoise(job.request, {});
    ASSERT_FALSE(missing);
    EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
    EXPECT_NE(missing.error().message.find("rt_hdr_calb_cnrm_large.tza, rt_hdr_calb_cnrm.tza"), std::string::npos)
        << missing.error().message;

    auto bad_quality = create_unet_backend(DenoiseBackendOptions{"unet", dir.string(), "ultra", 2, 0});
    ASSERT_FALSE(bad_quality);
    EXPECT_EQ(bad_quality.error().code, ErrorCode::kInvalidArgument);
}

TEST(UnetBackend, CorruptWeightsFailAtCreation) {
    const auto path = test::output_dir() / "corrupt.tza";
    std::ofstream(path) << "definitely not a tensor archive";
    auto backend = create_unet_backend(DenoiseBackendOptions{"unet", path.string(), "high", 1, 0});
    ASSERT_FALSE(backend);
    EXPECT_EQ(backend.error().code, ErrorCode::kFormatError);
    EXPECT_NE(backend.error().message.find("corrupt.tza"), std::string::npos);
}

TEST(UnetBackend, ChannelMismatchIsInvalidArgument) {
    const auto path = test::output_dir() / "w.tza";
    write_weights(path, unet_small(9), 5);
    auto backend = create_unet_backend(DenoiseBackendOptions{"unet", path.string(), "high", 1, 0});
    ASSERT_TRUE(backend);
    Job job(3);
    const Status s = (*backend)->denoise(job.request, {});
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(s.error().message.find("9 (color + albedo + normal)"), std::string::npos) << s.error().message;
}

std::unique_ptr<UnetDenoiser> small_tiled_denoiser(const std::filesystem::path& dir) {
    write_weights(dir / "w.tza", unet_small(9), 5);
    UnetDenoiserOptions options;
    options.weights = dir / "w.tza";
    options.threads = 2;
    options.min_tile = 224;
    options.max_memory_mb = 1;
    auto denoiser = UnetDenoiser::create(options);
    EXPECT_TRUE(denoiser);
    return denoiser ? std::move(*denoiser) : nullptr;
}

TEST(UnetBackend, ProgressIsMonotoneAndEndsAtOne) {
    auto denoiser = small_tiled_denoiser(test::output_dir());
    ASSERT_TRUE(denoiser);
    Job job(9, 300, 40);
    std::vector<float> progress;
    DenoiseControl control;
    control.progress = [&](float f) { progress.push_back(f); };
    ASSERT_TRUE(denoiser->denoise(job.request, control));
    EXPECT_EQ(denoiser->last_tile_count(), 4u);
    ASSERT_GT(progress.size(), 4u * 16u);  // at least one report per conv per tile
    for (size_t i = 1; i < progress.size(); ++i) EXPECT_GE(progress[i], progress[i - 1]);
    EXPECT_EQ(progress.back(), 1.0f);
}

TEST(UnetBackend, CancelBeforeStart) {
    auto denoiser = small_tiled_denoiser(test::output_dir());
    ASSERT_TRUE(denoiser);
    Job job(9);
    std::atomic<bool> cancel{true};
    DenoiseControl control;
    control.cancel = &cancel;
    const Status s = denoiser->denoise(job.request, control);
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().code, ErrorCode::kCancelled);
}

TEST(UnetBackend, CancelBetweenLayers) {
    auto denoiser = small_tiled_denoiser(test::output_dir());
    ASSERT_TRUE(denoiser);
    Job job(9);
    std::atomic<bool> cancel{false};
    int reports = 0;
    DenoiseControl control;
    control.cancel = &cancel;
    control.progress = [&](float) {
        if (++reports == 3) cancel = true;  // within the first tile's layers
    };
    const Status s = denoiser->denoise(job.request, control);
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().code, ErrorCode::kCancelled);
    EXPECT_EQ(reports, 3);  // stopped right after the layer during which cancel was set
}

TEST(UnetBackend, CancelBetweenTiles) {
    auto denoiser = small_tiled_denoiser(test::output_dir());
    ASSERT_TRUE(denoiser);
    Job job(9, 300, 40);
    std::atomic<bool> cancel{false};
    float last = 0.0f;
    DenoiseControl control;
    control.cancel = &cancel;
    control.progress = [&](float f) {
        last = f;
        if (f >= 0.5f) cancel = true;  // end of the second of four tiles
    };
    const Status s = denoiser->denoise(job.request, control);
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().code, ErrorCode::kCancelled);
    EXPECT_GE(last, 0.5f);
    EXPECT_LT(last, 0.75f);
}

// Speed at 512 x 512 (unet, 9 inputs), one thread and all threads. Run by hand:
//   himalaya_framework_tests --gtest_also_run_disabled_tests --gtest_filter='UnetPerf.*'
TEST(UnetPerf, DISABLED_Gflops512) {
    const auto dir = test::output_dir();
    write_weights(dir / "w.tza", unet(9), 5);
    for (uint32_t threads : {1u, 0u}) {
        UnetDenoiserOptions options;
        options.weights = dir / "w.tza";
        options.threads = threads;
        auto denoiser = UnetDenoiser::create(options);
        ASSERT_TRUE(denoiser);
        Job job(9, 512, 512);
        ASSERT_TRUE((*denoiser)->denoise(job.request, {}));  // warm-up: builds the primitives
        double best = 1e30;
        for (int i = 0; i < 3; ++i) {
            const auto t0 = std::chrono::steady_clock::now();
            ASSERT_TRUE((*denoiser)->denoise(job.request, {}));
            best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        }
        if (threads == 1) {
            for (uint32_t size : {512u, 1088u, 2160u}) {
                auto bytes = UnetEngine::estimate_bytes(*(*denoiser)->network(), size, size);
                ASSERT_TRUE(bytes);
                std::cout << "[ perf ] activation arena for a " << size << "x" << size
                          << " tile: " << double(*bytes) / double(size * size) << " bytes/px\n";
            }
        }
        const double flops = (*denoiser)->flops(512, 512);
        std::cout << "[ perf ] unet 9ch 512x512 threads=" << (threads ? std::to_string(threads) : "all") << ": "
                  << best * 1e3 << " ms, " << flops / best * 1e-9 << " GFLOP/s\n";
        std::map<std::string, double> by_kind;
        for (const UnetStepTiming& t : (*denoiser)->last_timings())
            by_kind[t.flops > 0.0 ? "conv" : t.label] += t.seconds * 1e3;
        for (const auto& [kind, ms] : by_kind) std::cout << "[ perf ]   " << kind << " " << ms << " ms\n";
        if (std::getenv("HIMALAYA_PERF_STEPS"))
            for (const UnetStepTiming& t : (*denoiser)->last_timings())
                std::cout << "[ perf ]     " << t.label << " " << t.seconds * 1e3 << " ms\n";
    }
}

}  // namespace
}  // namespace himalaya::denoise
