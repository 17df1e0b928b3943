#include <himalaya/passes/tonemap_operators.h>

#include <algorithm>
#include <cmath>

namespace himalaya::passes {

namespace {

using Mat3 = std::array<std::array<double, 3>, 3>;  // row-major: out[r] = sum_c m[r][c] * in[c]

Rgb mul(const Mat3& m, Rgb v) {
    return {m[0][0] * v.r + m[0][1] * v.g + m[0][2] * v.b, m[1][0] * v.r + m[1][1] * v.g + m[1][2] * v.b,
            m[2][0] * v.r + m[2][1] * v.g + m[2][2] * v.b};
}

template <typename F>
Rgb each(Rgb v, F&& f) {
    return {f(v.r), f(v.g), f(v.b)};
}

double clamp01(double v) {
    return std::clamp(v, 0.0, 1.0);
}

std::string operator_names() {
    std::string names;
    for (const TonemapOperator op : kTonemapOperators) {
        if (!names.empty()) names += ", ";
        names += tonemap_operator_name(op);
    }
    return names;
}

}  // namespace

const char* tonemap_operator_name(TonemapOperator op) {
    switch (op) {
        case TonemapOperator::kAces:
            return "aces";
        case TonemapOperator::kAcesHill:
            return "aces-hill";
        case TonemapOperator::kAgx:
            return "agx";
        case TonemapOperator::kPbrNeutral:
            return "pbr-neutral";
        case TonemapOperator::kReinhard:
            return "reinhard";
        case TonemapOperator::kNone:
            return "none";
        case TonemapOperator::kLut:
            return "lut";
    }
    return "?";
}

Result<TonemapOperator> parse_tonemap_operator(std::string_view name) {
    for (const TonemapOperator op : kTonemapOperators) {
        if (name == tonemap_operator_name(op)) return op;
    }
    return make_error(ErrorCode::kInvalidArgument,
                      "unknown tone mapper '" + std::string(name) + "' (valid: " + operator_names() + ")");
}

Result<AgxLook> parse_agx_look(std::string_view name) {
    if (name == "none") return AgxLook::kNone;
    if (name == "punchy") return AgxLook::kPunchy;
    return make_error(ErrorCode::kInvalidArgument,
                      "unknown AgX look '" + std::string(name) + "' (valid: none, punchy)");
}

Status validate(const TonemapSettings& settings) {
    if (!std::isfinite(settings.reinhard_white) || settings.reinhard_white <= 0.0f) {
        return make_error(ErrorCode::kInvalidArgument, "the Reinhard white point must be a finite value > 0, not " +
                                                           std::to_string(settings.reinhard_white));
    }
    const AutoExposureSettings& ae = settings.auto_exposure;
    if (ae.percentile_key && !(ae.percentile > 0.0f && ae.percentile < 1.0f)) {
        return make_error(ErrorCode::kInvalidArgument,
                          "the exposure percentile must lie in (0, 1), not " + std::to_string(ae.percentile));
    }
    if (!std::isfinite(ae.compensation_ev) || !(ae.adaptation_rate >= 0.0f) || !std::isfinite(ae.adaptation_rate)) {
        return make_error(ErrorCode::kInvalidArgument,
                          "exposure compensation must be finite and the adaptation rate finite and >= 0");
    }
    if (!(ae.min_log2 < ae.max_log2) || !std::isfinite(ae.min_log2) || !std::isfinite(ae.max_log2) ||
        !(ae.min_exposure_ev <= ae.max_exposure_ev)) {
        return make_error(ErrorCode::kInvalidArgument, "automatic exposure ranges must be finite and ordered");
    }
    if (settings.output != OutputTransform::kSrgb && settings.output != OutputTransform::kPq &&
        settings.output != OutputTransform::kScRgb) {
        return make_error(ErrorCode::kInvalidArgument, "unknown output transform value");
    }
    if (!std::isfinite(settings.paper_white_nits) || settings.paper_white_nits < 1.0f ||
        settings.paper_white_nits > 10000.0f) {
        return make_error(ErrorCode::kInvalidArgument, "the paper white must lie in 1..10000 nits, not " +
                                                           std::to_string(settings.paper_white_nits));
    }
    if (settings.op == TonemapOperator::kLut && settings.output != OutputTransform::kSrgb) {
        return make_error(ErrorCode::kInvalidArgument,
                          "an OpenColorIO/LUT transform already encodes for its display: use the sRGB output");
    }
    if (settings.op == TonemapOperator::kLut) {
        const DisplayLut* lut = settings.lut.get();
        if (!lut || lut->size < 2 || lut->size > 128 ||
            lut->rgb.size() != size_t(lut->size) * lut->size * lut->size * 3 ||
            !(lut->shaper_min_ev < lut->shaper_max_ev)) {
            return make_error(ErrorCode::kInvalidArgument,
                              "the LUT tone mapper needs a LUT of 2..128 samples per axis and an ordered shaper range");
        }
    }
    bool known = settings.op == TonemapOperator::kLut;
    for (const TonemapOperator op : kTonemapOperators) known = known || op == settings.op;
    if (!known) return make_error(ErrorCode::kInvalidArgument, "unknown tone mapping operator value");
    if (settings.agx_look != AgxLook::kNone && settings.agx_look != AgxLook::kPunchy) {
        return make_error(ErrorCode::kInvalidArgument, "unknown AgX look value");
    }
    return {};
}

double tonemap_sanitize_reference(double v, double limit) {
    if (std::isnan(v) || v < 0.0) return 0.0;
    return std::min(v, limit);
}

Rgb aces_narkowicz_reference(Rgb x) {
    return each(x, [](double v) { return clamp01((v * (2.51 * v + 0.03)) / (v * (2.43 * v + 0.59) + 0.14)); });
}

Rgb aces_hill_reference(Rgb x) {
    static constexpr Mat3 kInput = {
        {{0.59719, 0.35458, 0.04823}, {0.07600, 0.90834, 0.01566}, {0.02840, 0.13383, 0.83777}}};
    static constexpr Mat3 kOutput = {
        {{1.60475, -0.53108, -0.07367}, {-0.10208, 1.10813, -0.00605}, {-0.00327, -0.07276, 1.07602}}};
    const Rgb fitted = each(mul(kInput, x), [](double v) {
        return (v * (v + 0.0245786) - 0.000090537) / (v * (0.983729 * v + 0.4329510) + 0.238081);
    });
    return each(mul(kOutput, fitted), clamp01);
}

Rgb agx_reference(Rgb x, AgxLook look) {
    // Rows of Wrensch's matrices (his GLSL lists them column by column).
    static constexpr Mat3 kInset = {{{0.842479062253094, 0.0784335999999992, 0.0792237451477643},
                                     {0.0423282422610123, 0.878468636469772, 0.0791661274605434},
                                     {0.0423756549057051, 0.0784336, 0.879142973793104}}};
    static constexpr Mat3 kOutset = {{{1.19687900512017, -0.0980208811401368, -0.0990297440797205},
                                      {-0.0528968517574562, 1.15190312990417, -0.0989611768448433},
                                      {-0.0529716355144438, -0.0980434501171241, 1.15107367264116}}};
    static constexpr double kMinEv = -12.47393;
    static constexpr double kMaxEv = 4.026069;
    Rgb v = each(mul(kInset, x), [](double c) {
        const double e = std::clamp(std::log2(std::max(c, 1e-10)), kMinEv, kMaxEv);
        const double t = (e - kMinEv) / (kMaxEv - kMinEv);
        const double t2 = t * t, t4 = t2 * t2;
        return 15.5 * t4 * t2 - 40.14 * t4 * t + 31.96 * t4 - 6.868 * t2 * t + 0.4298 * t2 + 0.1191 * t - 0.00232;
    });
    if (look == AgxLook::kPunchy) {
        v = each(v, [](double c) { return std::pow(std::max(c, 0.0), 1.35); });
        const double luma = 0.2126 * v.r + 0.7152 * v.g + 0.0722 * v.b;
        v = each(v, [luma](double c) { return luma + 1.4 * (c - luma); });
    }
    return each(mul(kOutset, v), [](double c) { return clamp01(std::pow(std::max(c, 0.0), 2.2)); });
}

Rgb pbr_neutral_reference(Rgb color) {
    constexpr double kStartCompression = 0.8 - 0.04;
    constexpr double kDesaturation = 0.15;
    const double x = std::min({color.r, color.g, color.b});
    const double offset = x < 0.08 ? x - 6.25 * x * x : 0.04;
    color = each(color, [offset](double c) { return c - offset; });
    const double peak = std::max({color.r, color.g, color.b});
    if (peak < kStartCompression) return each(color, clamp01);
    constexpr double kD = 1.0 - kStartCompression;
    const double new_peak = 1.0 - kD * kD / (peak + kD - kStartCompression);
    color = each(color, [&](double c) { return c * new_peak / peak; });
    const double g = 1.0 - 1.0 / (kDesaturation * (peak - new_peak) + 1.0);
    return each(color, [&](double c) { return clamp01(c + (new_peak - c) * g); });
}

Rgb reinhard_reference(Rgb x, double white) {
    return each(x, [white](double v) { return clamp01(v * (1.0 + v / (white * white)) / (1.0 + v)); });
}

Rgb tonemap_reference(Rgb hdr, double exposure, const TonemapSettings& settings) {
    const double inf = INFINITY;
    const double limit = settings.op == TonemapOperator::kAces ? 64.0 : 65504.0;
    const Rgb x = each(hdr, [&](double v) {
        return tonemap_sanitize_reference(tonemap_sanitize_reference(v, inf) * exposure, limit);
    });
    switch (settings.op) {
        case TonemapOperator::kAces:
            return aces_narkowicz_reference(x);
        case TonemapOperator::kAcesHill:
            return aces_hill_reference(x);
        case TonemapOperator::kAgx:
            return agx_reference(x, settings.agx_look);
        case TonemapOperator::kPbrNeutral:
            return pbr_neutral_reference(x);
        case TonemapOperator::kReinhard:
            return reinhard_reference(x, settings.reinhard_white);
        case TonemapOperator::kNone:
            return each(x, clamp01);
        case TonemapOperator::kLut: {
            if (!settings.lut) return {};
            const double in[3] = {x.r, x.g, x.b};
            double out[3];
            apply_display_lut_reference(*settings.lut, in, out);
            return each({out[0], out[1], out[2]},
                        [](double v) { return double(base::linear_from_srgb(float(clamp01(v)))); });
        }
    }
    return x;
}

double auto_exposure_reference(std::span<const float> luminances, const AutoExposureSettings& settings) {
    const double range = double(settings.max_log2) - settings.min_log2;
    std::array<uint64_t, 256> bins{};
    for (const float l : luminances) {
        if (std::isnan(l)) continue;
        if (l <= 0.0f) {
            ++bins[0];
            continue;
        }
        const double t = (std::log2(double(l)) - settings.min_log2) / range;
        if (t < 0.0) {
            ++bins[0];
            continue;
        }
        ++bins[1 + size_t(std::min(t * 255.0, 254.0))];
    }
    uint64_t total = 0;
    for (size_t b = 1; b < bins.size(); ++b) total += bins[b];
    const auto bin_log2 = [&](double b) { return settings.min_log2 + b / 255.0 * range; };
    if (total == 0) {
        return std::exp2(std::clamp(double(settings.compensation_ev), double(settings.min_exposure_ev),
                                    double(settings.max_exposure_ev)));
    }
    double key_log2 = bin_log2(255.0);
    if (!settings.percentile_key) {
        double sum = 0.0;
        for (size_t b = 1; b < bins.size(); ++b) sum += double(bins[b]) * bin_log2(double(b) - 0.5);
        key_log2 = sum / double(total);
    } else {
        const double want = settings.percentile * double(total);
        double below = 0.0;
        for (size_t b = 1; b < bins.size(); ++b) {
            const double c = double(bins[b]);
            if (c > 0.0 && below + c >= want) {
                key_log2 = bin_log2(double(b - 1) + std::clamp((want - below) / c, 0.0, 1.0));
                break;
            }
            below += c;
        }
    }
    return std::exp2(std::clamp(std::log2(0.18) - key_log2 + settings.compensation_ev, double(settings.min_exposure_ev),
                                double(settings.max_exposure_ev)));
}

double pq_encode_reference(double nits) {
    constexpr double kM1 = 2610.0 / 16384.0, kM2 = 2523.0 / 4096.0 * 128.0;
    constexpr double kC1 = 3424.0 / 4096.0, kC2 = 2413.0 / 4096.0 * 32.0, kC3 = 2392.0 / 4096.0 * 32.0;
    const double y = std::pow(std::clamp(nits / 10000.0, 0.0, 1.0), kM1);
    return std::pow((kC1 + kC2 * y) / (1.0 + kC3 * y), kM2);
}

Rgb rec709_to_rec2020(Rgb c) {
    return {0.627404 * c.r + 0.329283 * c.g + 0.043313 * c.b, 0.069097 * c.r + 0.919540 * c.g + 0.011362 * c.b,
            0.016391 * c.r + 0.088013 * c.g + 0.895595 * c.b};
}

Rgb tonemap_hdr_reference(Rgb hdr, double exposure, const TonemapSettings& settings) {
    Rgb display;
    if (settings.op == TonemapOperator::kNone) {
        const double limit = 10000.0 / settings.paper_white_nits;
        display = each(hdr, [&](double v) {
            return std::min(tonemap_sanitize_reference(tonemap_sanitize_reference(v, INFINITY) * exposure, 65504.0),
                            limit);
        });
    } else {
        display = tonemap_reference(hdr, exposure, settings);
    }
    const double white = settings.paper_white_nits;
    if (settings.output == OutputTransform::kScRgb) return each(display, [&](double v) { return v * white / 80.0; });
    return each(rec709_to_rec2020(display), [&](double v) { return pq_encode_reference(v * white); });
}

uint8_t srgb8_reference(double display_linear) {
    return uint8_t(std::lround(double(base::srgb_encode(float(display_linear))) * 255.0));
}

}  // namespace himalaya::passes
