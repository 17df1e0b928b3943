#pragma once
// The display transforms of the TonemappingPass: their names, their settings, and a CPU reference
// of each (double precision, written from the published formulas; the GLSL sources are
// shaders/common/tonemap_*.glsl). Formulations and sources: docs/display-transforms.md.
//
// Threading: plain values and pure functions; any thread.
#include <himalaya/base/color.h>
#include <himalaya/base/result.h>
#include <himalaya/passes/display_lut.h>

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

namespace himalaya::passes {

// Values match the TONEMAP_* defines of shaders/common/tonemap_pass.glsl.
enum class TonemapOperator : uint32_t {
    kAces = 0,        // Narkowicz 2015 fit (the seed's curve; default)
    kAcesHill = 1,    // Stephen Hill's fitted RRT+ODT
    kAgx = 2,         // AgX, minimal formulation (Wrensch), optional punchy look
    kPbrNeutral = 3,  // Khronos PBR Neutral
    kReinhard = 4,    // extended Reinhard with a white point, per channel
    kNone = 5,        // clamp to [0, 1]
    kLut = 6,         // a baked 3D LUT (TonemapSettings::lut), e.g. an OpenColorIO display/view
};
inline constexpr std::array<TonemapOperator, 6> kTonemapOperators = {
    TonemapOperator::kAces,       TonemapOperator::kAcesHill, TonemapOperator::kAgx,
    TonemapOperator::kPbrNeutral, TonemapOperator::kReinhard, TonemapOperator::kNone};

enum class AgxLook : uint32_t { kNone = 0, kPunchy = 1 };

// kTonemapOperators are the analytic operators (kLut needs a LUT and is not listed).
// The CLI name of an operator ("aces", "aces-hill", "agx", "pbr-neutral", "reinhard", "none",
// "lut").
[[nodiscard]] const char* tonemap_operator_name(TonemapOperator op);
// Parses a CLI name; the error lists the valid names.
[[nodiscard]] Result<TonemapOperator> parse_tonemap_operator(std::string_view name);
// "none" or "punchy"; the error lists the valid names.
[[nodiscard]] Result<AgxLook> parse_agx_look(std::string_view name);

// Automatic exposure (TonemappingPass): a GPU histogram of log2 luminance of the source, a key
// luminance from it, exposure = 0.18 / key * 2^compensation_ev, adapted over time. Nothing is
// read back. When off, the GlobalUBO's exposure (2^EV) applies as before.
struct AutoExposureSettings {
    bool enabled = false;
    bool percentile_key = false;  // false: log-average of the non-black pixels; true: `percentile`
    float percentile = 0.5f;      // fraction of non-black pixels darker than the key, in (0, 1)
    float compensation_ev = 0.0f;
    // Adaptation in log2 space: each frame moves 1 - exp(-rate * frame_seconds) of the way to the
    // target; 0 = instant. The first frame (and the first after reset) is always instant.
    float adaptation_rate = 0.0f;  // 1/s
    float frame_seconds = 0.0f;    // time since the previous frame; <= 0 counts as 1/60 s
    float min_log2 = -16.0f;       // histogram range of log2 luminance (below: black, not counted)
    float max_log2 = 16.0f;
    float min_exposure_ev = -20.0f;  // the exposure is clamped to [2^min, 2^max]
    float max_exposure_ev = 20.0f;
    bool operator==(const AutoExposureSettings&) const = default;
};

// What the pass writes. kSrgb: display values sRGB-encoded (or linear into an sRGB target);
// kPq: HDR10, BT.2020 primaries and the SMPTE ST 2084 curve, 1.0 of the operator's output at
// `paper_white_nits` (into a UNORM target: R16G16B16A16 stills, A2B10G10R10 swapchains); kScRgb:
// linear BT.709 with 1.0 = 80 nits (VK_COLOR_SPACE_EXTENDED_SRGB_LINEAR_EXT, float targets).
// With an HDR output, kNone keeps values above 1 (up to 10000 nits) instead of clipping them.
enum class OutputTransform : uint32_t { kSrgb = 0, kPq = 1, kScRgb = 2 };

// What the pass does after exposure. The defaults are the seed's behaviour (ACES, no dithering),
// so hosts get bit-identical output until they opt in; the `himalaya` tool turns dithering on.
struct TonemapSettings {
    TonemapOperator op = TonemapOperator::kAces;
    AgxLook agx_look = AgxLook::kNone;  // AgX only
    float reinhard_white = 4.0f;        // Reinhard only: exposed value mapped to white (> 0)
    // Triangular-PDF noise of one 8-bit step (two uniform +-1/2 LSB values) added before
    // quantization; applied only to 8-bit UNORM/sRGB targets, never to exact black or white.
    bool dither = false;
    uint32_t dither_seed = 0;  // noise pattern: the blue-noise tile's offset (0: none)
    // Temporal dithering: the pass adds the number of frames it has recorded to dither_seed, so the
    // noise moves every frame (the eye averages it; stills are unaffected: their one frame is 0).
    bool temporal_dither = false;
    AutoExposureSettings auto_exposure;
    OutputTransform output = OutputTransform::kSrgb;
    float paper_white_nits = 203.0f;  // HDR outputs: nits of display value 1.0 (ITU-R BT.2408: 203)
    // kLut: the baked transform (required then). Compared by pointer: a new LUT is a new pointer.
    std::shared_ptr<const DisplayLut> lut;
    bool operator==(const TonemapSettings&) const = default;
};

// Checks the parameters (reinhard_white finite and > 0, percentile in (0, 1), ranges ordered,
// rates >= 0, a well-formed LUT for kLut); kInvalidArgument names the bad one.
[[nodiscard]] Status validate(const TonemapSettings& settings);

// --- CPU references (linear display value in [0, 1] of an exposed linear Rec. 709 value) ---------

struct Rgb {
    double r = 0.0, g = 0.0, b = 0.0;
};

// Seed input rules: NaN and negatives 0, values above `limit` clamped to it (+Inf gives white).
[[nodiscard]] double tonemap_sanitize_reference(double v, double limit);

[[nodiscard]] Rgb aces_narkowicz_reference(Rgb x);
[[nodiscard]] Rgb aces_hill_reference(Rgb x);
[[nodiscard]] Rgb agx_reference(Rgb x, AgxLook look);
[[nodiscard]] Rgb pbr_neutral_reference(Rgb x);
[[nodiscard]] Rgb reinhard_reference(Rgb x, double white);

// The whole pass for one HDR texel without dithering: sanitize, exposure, operator, as the shader
// does (ACES clamps the exposed value to 64, the others to 65504). Debug modes are not modelled.
// kLut returns the linear value whose sRGB encoding is the LUT's code value.
[[nodiscard]] Rgb tonemap_reference(Rgb hdr, double exposure, const TonemapSettings& settings);
// The exposure the histogram measures for these luminances with instant adaptation (same bins as
// shaders/common/exposure.glsl; NaN skipped, black and values below 2^min_log2 not counted).
[[nodiscard]] double auto_exposure_reference(std::span<const float> luminances, const AutoExposureSettings& settings);

// SMPTE ST 2084 (PQ) code value in [0, 1] of a luminance in nits (clamped to [0, 10000]).
[[nodiscard]] double pq_encode_reference(double nits);
// Linear BT.709 -> linear BT.2020 (ITU-R BT.2087).
[[nodiscard]] Rgb rec709_to_rec2020(Rgb c);
// The whole pass for an HDR output transform (kPq: code values, kScRgb: linear values).
[[nodiscard]] Rgb tonemap_hdr_reference(Rgb hdr, double exposure, const TonemapSettings& settings);

// 8-bit sRGB code of a display value (base::srgb_encode, rounded to nearest).
[[nodiscard]] uint8_t srgb8_reference(double display_linear);

}  // namespace himalaya::passes
