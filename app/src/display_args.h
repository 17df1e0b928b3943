#pragma once
// The display-transform flags `render`, `tonemap` and `view` share (--tonemap, --agx-look,
// --reinhard-white, --no-dither), declared and validated in one place.
#include <himalaya/passes/tonemap_operators.h>

#include <CLI/CLI.hpp>

#include <string>

namespace himalaya::app {

struct DisplayArgs {
    std::string tonemap = "aces";
    std::string agx_look = "none";
    float reinhard_white = 4.0f;
    bool no_dither = false;
};

void add_display_options(CLI::App* cmd, DisplayArgs& args);

// One clear error per bad value (the unknown-name errors list the valid names). Dithering is on
// unless --no-dither (it only ever applies to 8-bit targets).
[[nodiscard]] Result<passes::TonemapSettings> make_tonemap_settings(const DisplayArgs& args);

}  // namespace himalaya::app
