#pragma once
// OIDN's RT-filter input/output transforms (docs/unet.md): the PU transfer with its fp16-range
// normalisation, sRGB, autoexposure, and the per-channel encode/decode of color, albedo, normal.
#include <himalaya/denoise/denoise_backend.h>

namespace himalaya::denoise {

// PU curve (fit of PU2, 100 cd/m^2), unnormalised.
[[nodiscard]] float pu_forward(float y);
[[nodiscard]] float pu_inverse(float x);
// 1 / PU(65504) and its reciprocal, computed in fp32 as OIDN does.
[[nodiscard]] float pu_norm_scale();
[[nodiscard]] float pu_rcp_norm_scale();

// OIDN autoexposure over the whole image: ~16 px bins, mean luminance per bin of sanitized color,
// key 0.18 over the geometric mean of bins > 1e-8; 1 when no bin qualifies. Sums in double.
[[nodiscard]] float autoexposure(const HostImageView& color);

enum class UnetTransfer { kPu, kSrgb, kLinear };

// The transform of the main (color) channels for one request.
struct ColorTransform {
    UnetTransfer transfer = UnetTransfer::kPu;
    bool hdr = true;
    float input_scale = 1.0f;   // exposure or the user's input_scale
    float output_scale = 1.0f;  // 1 / input_scale, 0 when input_scale is 0

    // Picks transfer and scales like OIDN: hdr -> PU with autoexposure (input_scale NaN) or the
    // given scale; LDR -> sRGB transfer, or linear when the input is already sRGB-encoded.
    [[nodiscard]] static ColorTransform for_request(const DenoiseRequest& request);
    // scale, NaN -> 0, clamp [0, FLT_MAX] (hdr) or [0, 1], transfer.
    [[nodiscard]] float encode(float v) const;
    // NaN -> 0, max 0, inverse transfer, min 1 (LDR), x output_scale.
    [[nodiscard]] float decode(float x) const;
};

// NaN -> 0, clamp [0, 1].
[[nodiscard]] float encode_albedo(float v);
// NaN -> 0, clamp [-1, 1], then x 0.5 + 0.5.
[[nodiscard]] float encode_normal(float v);

}  // namespace himalaya::denoise
