// Automatic exposure: the luminance histogram layout shared by exposure_histogram.comp,
// exposure_adapt.comp and the tonemapping shaders (which read the adapted exposure). CPU
// reference: passes/post/include/himalaya/passes/tonemap_operators.h (auto_exposure_reference).
#ifndef HIMALAYA_EXPOSURE_GLSL
#define HIMALAYA_EXPOSURE_GLSL

#define EXPOSURE_BINS 256u

// Bin of a luminance: 0 for black (<= 0, or below 2^min_log2), 1..255 uniformly over
// [min_log2, max_log2] (values above land in 255); NaN is never counted (returns EXPOSURE_BINS).
uint exposure_bin(float luminance, float min_log2, float log2_range) {
    if (isnan(luminance)) return EXPOSURE_BINS;
    if (luminance <= 0.0) return 0u;
    float t = (log2(luminance) - min_log2) / log2_range;
    if (t < 0.0) return 0u;
    return 1u + uint(min(t * 255.0, 254.0));
}

// The adapted exposure, written by exposure_adapt.comp, read by the tonemapping pass.
struct ExposureState {
    float exposure;       // linear multiplier applied before the operator (compensation included)
    float key_luminance;  // the measured key (log-average or percentile luminance)
    uint counted;         // pixels in bins 1..255 of the last histogram
    uint valid;           // 0 until the first adaptation (which is then instant)
};

#endif
