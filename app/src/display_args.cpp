#include "display_args.h"

#ifdef HIMALAYA_HAS_OCIO
#include <himalaya/passes/ocio_display.h>
#endif

#include <cmath>

namespace himalaya::app {

void add_display_options(CLI::App* cmd, DisplayArgs& args) {
    cmd->add_option("--tonemap", args.tonemap,
                    "display transform: aces, aces-hill, agx, pbr-neutral, reinhard, none, ocio (default: aces; none "
                    "with --output-transform pq)");
    cmd->add_option("--agx-look", args.agx_look, "AgX look: none or punchy")->capture_default_str();
    cmd->add_option("--reinhard-white", args.reinhard_white, "Reinhard: exposed value that maps to white")
        ->capture_default_str();
    cmd->add_flag("--no-dither", args.no_dither, "no dithering of 8-bit output");
    cmd->add_flag("--static-dither", args.static_dither,
                  "the same dither noise every frame (view; by default it moves each frame)");
    cmd->add_option("--exposure", args.exposure, "manual (2^--ev) or auto (GPU histogram; --ev compensates)")
        ->capture_default_str();
    cmd->add_option("--exposure-key", args.exposure_key, "auto exposure key: average (log-average) or percentile")
        ->capture_default_str();
    cmd->add_option("--exposure-percentile", args.exposure_percentile,
                    "percentile key: fraction of pixels darker than mid grey, in (0, 1)")
        ->capture_default_str();
    cmd->add_option("--exposure-adaptation", args.exposure_adaptation,
                    "auto exposure adaptation rate in 1/s (0 = instant)")
        ->capture_default_str();
    cmd->add_option("--ocio-config", args.ocio_config, "OpenColorIO config (default $OCIO); implies --tonemap ocio");
    cmd->add_option("--ocio-display", args.ocio_display, "OpenColorIO display (default: the config's)");
    cmd->add_option("--ocio-view", args.ocio_view, "OpenColorIO view (default: the display's)");
    cmd->add_option("--ocio-look", args.ocio_look, "OpenColorIO look (default: the view's own)");
    cmd->add_option("--ocio-lut-size", args.ocio_lut_size, "samples per axis of the baked 3D LUT (2..128)")
        ->capture_default_str();
}

void add_output_options(CLI::App* cmd, DisplayArgs& args) {
    cmd->add_option("--output-transform", args.output_transform,
                    "srgb (8-bit PNG) or pq (16-bit PNG, HDR10: BT.2020 + SMPTE ST 2084)")
        ->capture_default_str();
    cmd->add_option("--paper-white", args.paper_white, "HDR output: nits of display value 1.0")->capture_default_str();
}

Result<passes::TonemapSettings> make_tonemap_settings(const DisplayArgs& args, float ev) {
    passes::TonemapSettings s;
    if (args.output_transform != "srgb" && args.output_transform != "pq") {
        return make_error(ErrorCode::kInvalidArgument,
                          "--output-transform must be 'srgb' or 'pq', not '" + args.output_transform + "'");
    }
    if (!std::isfinite(args.paper_white) || args.paper_white < 1.0f || args.paper_white > 10000.0f) {
        return make_error(ErrorCode::kInvalidArgument,
                          "--paper-white must lie in 1..10000 nits, not " + std::to_string(args.paper_white));
    }
    s.output = args.output_transform == "pq" ? passes::OutputTransform::kPq : passes::OutputTransform::kSrgb;
    s.paper_white_nits = args.paper_white;
    const std::string tonemap = !args.tonemap.empty()                      ? args.tonemap
                                : s.output == passes::OutputTransform::kPq ? "none"
                                                                           : "aces";
    const bool ocio = tonemap == "ocio" || !args.ocio_config.empty() || !args.ocio_display.empty() ||
                      !args.ocio_view.empty() || !args.ocio_look.empty();
    if (ocio) {
        if (!args.tonemap.empty() && args.tonemap != "ocio") {
            return make_error(
                ErrorCode::kInvalidArgument,
                "--ocio-* flags select the OpenColorIO transform; they cannot be combined with --tonemap " +
                    args.tonemap);
        }
        if (s.output != passes::OutputTransform::kSrgb) {
            return make_error(ErrorCode::kInvalidArgument,
                              "an OpenColorIO view encodes for its own display: use --output-transform srgb");
        }
#ifdef HIMALAYA_HAS_OCIO
        passes::OcioDisplaySettings o{args.ocio_config, args.ocio_display, args.ocio_view, args.ocio_look,
                                      args.ocio_lut_size};
        auto lut = passes::bake_ocio_display(o);
        if (!lut) return lut.error();
        s.op = passes::TonemapOperator::kLut;
        s.lut = std::make_shared<const passes::DisplayLut>(std::move(*lut));
#else
        return make_error(ErrorCode::kInvalidArgument,
                          "this build has no OpenColorIO (libopencolorio-dev was missing)");
#endif
    } else {
        auto op = passes::parse_tonemap_operator(tonemap);
        if (!op) {
            return make_error(ErrorCode::kInvalidArgument,
                              "--tonemap: " + op.error().message.substr(0, op.error().message.size() - 1) + ", ocio)");
        }
        s.op = *op;
    }
    auto look = passes::parse_agx_look(args.agx_look);
    if (!look) return make_error(ErrorCode::kInvalidArgument, "--agx-look: " + look.error().message);
    s.agx_look = *look;
    s.reinhard_white = args.reinhard_white;
    if (!std::isfinite(args.reinhard_white) || args.reinhard_white <= 0.0f) {
        return make_error(ErrorCode::kInvalidArgument,
                          "--reinhard-white must be a finite value > 0, not " + std::to_string(args.reinhard_white));
    }
    s.dither = !args.no_dither;
    s.temporal_dither = !args.static_dither;
    if (args.exposure != "manual" && args.exposure != "auto") {
        return make_error(ErrorCode::kInvalidArgument,
                          "--exposure must be 'manual' or 'auto', not '" + args.exposure + "'");
    }
    if (args.exposure_key != "average" && args.exposure_key != "percentile") {
        return make_error(ErrorCode::kInvalidArgument,
                          "--exposure-key must be 'average' or 'percentile', not '" + args.exposure_key + "'");
    }
    if (!(args.exposure_percentile > 0.0f && args.exposure_percentile < 1.0f)) {
        return make_error(ErrorCode::kInvalidArgument,
                          "--exposure-percentile must lie in (0, 1), not " + std::to_string(args.exposure_percentile));
    }
    if (!(args.exposure_adaptation >= 0.0f) || !std::isfinite(args.exposure_adaptation)) {
        return make_error(ErrorCode::kInvalidArgument, "--exposure-adaptation must be a finite rate >= 0, not " +
                                                           std::to_string(args.exposure_adaptation));
    }
    if (!std::isfinite(ev)) return make_error(ErrorCode::kInvalidArgument, "--ev must be finite");
    s.auto_exposure.enabled = args.exposure == "auto";
    s.auto_exposure.percentile_key = args.exposure_key == "percentile";
    s.auto_exposure.percentile = args.exposure_percentile;
    s.auto_exposure.adaptation_rate = args.exposure_adaptation;
    s.auto_exposure.compensation_ev = ev;
    HIMALAYA_TRY(passes::validate(s));
    return s;
}

}  // namespace himalaya::app
