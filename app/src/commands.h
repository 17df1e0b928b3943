#pragma once
// The `himalaya` subcommands. Each registers itself on the CLI11 app; its callback stores the
// process exit code in `*exit_code`.
#include "cli_common.h"

#include <CLI/CLI.hpp>

namespace himalaya::app {

void add_devices_command(CLI::App& app, CommonOptions& common, int* exit_code);
void add_render_command(CLI::App& app, CommonOptions& common, int* exit_code);
void add_tonemap_command(CLI::App& app, CommonOptions& common, int* exit_code);
void add_denoise_command(CLI::App& app, CommonOptions& common, int* exit_code);
void add_bench_command(CLI::App& app, CommonOptions& common, int* exit_code);
void add_dataset_command(CLI::App& app, CommonOptions& common, int* exit_code);
void add_view_command(CLI::App& app, CommonOptions& common, int* exit_code);

}  // namespace himalaya::app
