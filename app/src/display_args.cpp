#include "display_args.h"

#include <cmath>

namespace himalaya::app {

void add_display_options(CLI::App* cmd, DisplayArgs& args) {
    cmd->add_option("--tonemap", args.tonemap, "display transform: aces, aces-hill, agx, pbr-neutral, reinhard, none")
        ->capture_default_str();
    cmd->add_option("--agx-look", args.agx_look, "AgX look: none or punchy")->capture_default_str();
    cmd->add_option("--reinhard-white", args.reinhard_white, "Reinhard: exposed value that maps to white")
        ->capture_default_str();
    cmd->add_flag("--no-dither", args.no_dither, "no dithering of 8-bit output");
}

Result<passes::TonemapSettings> make_tonemap_settings(const DisplayArgs& args) {
    passes::TonemapSettings s;
    auto op = passes::parse_tonemap_operator(args.tonemap);
    if (!op) return make_error(ErrorCode::kInvalidArgument, "--tonemap: " + op.error().message);
    s.op = *op;
    auto look = passes::parse_agx_look(args.agx_look);
    if (!look) return make_error(ErrorCode::kInvalidArgument, "--agx-look: " + look.error().message);
    s.agx_look = *look;
    s.reinhard_white = args.reinhard_white;
    if (!std::isfinite(args.reinhard_white) || args.reinhard_white <= 0.0f) {
        return make_error(ErrorCode::kInvalidArgument,
                          "--reinhard-white must be a finite value > 0, not " + std::to_string(args.reinhard_white));
    }
    s.dither = !args.no_dither;
    return s;
}

}  // namespace himalaya::app
