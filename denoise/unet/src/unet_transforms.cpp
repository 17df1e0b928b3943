#include <himalaya/denoise/unet/unet_transforms.h>

#include <himalaya/base/color.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <vector>

namespace himalaya::denoise {
namespace {

constexpr float kPuA = 1.41283765e+03f;
constexpr float kPuB = 1.64593172e+00f;
constexpr float kPuC = 4.31384981e-01f;
constexpr float kPuD = -2.94139609e-03f;
constexpr float kPuE = 1.92653254e-01f;
constexpr float kPuF = 6.26026094e-03f;
constexpr float kPuG = 9.98620152e-01f;
constexpr float kPuY0 = 1.57945760e-06f;
constexpr float kPuY1 = 3.22087631e-02f;
constexpr float kPuX0 = 2.23151711e-03f;
constexpr float kPuX1 = 3.70974749e-01f;
constexpr float kHalfMax = 65504.0f;

float nan_to_zero(float v) {
    return std::isnan(v) ? 0.0f : v;
}

}  // namespace

float pu_forward(float y) {
    if (y <= kPuY0) return kPuA * y;
    if (y <= kPuY1) return kPuB * std::pow(y, kPuC) + kPuD;
    return kPuE * std::log(y + kPuF) + kPuG;
}

float pu_inverse(float x) {
    if (x <= kPuX0) return x / kPuA;
    if (x <= kPuX1) return std::pow((x - kPuD) / kPuB, 1.0f / kPuC);
    return std::exp((x - kPuG) / kPuE) - kPuF;
}

float pu_norm_scale() {
    static const float scale = 1.0f / pu_forward(kHalfMax);
    return scale;
}

float pu_rcp_norm_scale() {
    static const float rcp = 1.0f / pu_norm_scale();
    return rcp;
}

float autoexposure(const HostImageView& color) {
    return base::oidn_autoexposure(color.width, color.height, [&](uint32_t x, uint32_t y, float* rgb) {
        for (uint32_t c = 0; c < 3; ++c) rgb[c] = std::min(color.load(x, y, c), FLT_MAX);
    });
}

ColorTransform ColorTransform::for_request(const DenoiseRequest& request) {
    ColorTransform t;
    t.hdr = request.hdr;
    if (request.hdr) {
        t.transfer = UnetTransfer::kPu;
        t.input_scale = std::isnan(request.input_scale) ? autoexposure(request.color) : request.input_scale;
    } else {
        t.transfer = request.srgb ? UnetTransfer::kLinear : UnetTransfer::kSrgb;
        t.input_scale = std::isnan(request.input_scale) ? 1.0f : request.input_scale;
    }
    t.output_scale = t.input_scale != 0.0f ? 1.0f / t.input_scale : 0.0f;
    return t;
}

float ColorTransform::encode(float v) const {
    v = nan_to_zero(v * input_scale);
    v = std::clamp(v, 0.0f, hdr ? FLT_MAX : 1.0f);
    switch (transfer) {
        case UnetTransfer::kPu:
            return pu_forward(v) * pu_norm_scale();
        case UnetTransfer::kSrgb:
            return base::srgb_from_linear(v);
        case UnetTransfer::kLinear:
            return v;
    }
    return v;
}

float ColorTransform::decode(float x) const {
    float y = std::max(nan_to_zero(x), 0.0f);
    switch (transfer) {
        case UnetTransfer::kPu:
            y = pu_inverse(y * pu_rcp_norm_scale());
            break;
        case UnetTransfer::kSrgb:
            y = base::linear_from_srgb(y);
            break;
        case UnetTransfer::kLinear:
            break;
    }
    if (!hdr) y = std::min(y, 1.0f);
    return y * output_scale;
}

float encode_albedo(float v) {
    return std::clamp(nan_to_zero(v), 0.0f, 1.0f);
}

float encode_normal(float v) {
    return std::clamp(nan_to_zero(v), -1.0f, 1.0f) * 0.5f + 0.5f;
}

}  // namespace himalaya::denoise
