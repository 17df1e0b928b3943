#pragma once
// Shared pieces of the `himalaya` subcommands: errors as one line + exit code, progress bars,
// Vulkan context creation from the common flags.
#include <himalaya/base/atomic_file.h>
#include <himalaya/rhi/context.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>

namespace himalaya::app {

// Exit codes: 0 ok, 1 runtime failure, 2 bad input (usage, files), 3 no usable device.
inline constexpr int kExitFailure = 1;
inline constexpr int kExitBadInput = 2;
inline constexpr int kExitNoDevice = 3;
inline constexpr int kExitThresholdExceeded = 4;  // e.g. denoise --maxerror

// Prints "himalaya: <message>" on stderr (one line) and returns the exit code for `error`.
int report(const Error& error);
int exit_code_for(const Error& error);

struct CommonOptions {
    std::string device;       // --device: index or name substring
    bool validation = false;  // --validation
};

[[nodiscard]] Result<std::unique_ptr<rhi::Context>> make_context(const CommonOptions& options, bool swapchain = false);

// --width and --height are given together or not at all (one alone used to be ignored): fails
// with kInvalidArgument "--width and --height go together (give both, or neither for <neither>)".
[[nodiscard]] Status check_width_and_height(bool width_given, bool height_given, const char* neither);

// Writes a read-back R16G16B16A16_UNORM image (PQ code values) as an HDR10 PNG16 (alpha dropped),
// staged in `batch` when given.
[[nodiscard]] Status write_pq_png(const std::filesystem::path& path, uint32_t width, uint32_t height,
                                  const void* rgba16, base::FileBatch* batch = nullptr);

// Lower-cased extension of `path` without the dot ("png", "exr", "pfm").
std::string extension_of(const std::filesystem::path& path);

// A progress bar on stderr when it is a terminal; silent otherwise.
class Progress {
public:
    Progress(std::string label, uint64_t total, std::string unit);
    void update(uint64_t done);
    void finish();

private:
    std::string label_;
    uint64_t total_;
    std::string unit_;
    bool tty_;
    std::chrono::steady_clock::time_point start_;
    std::chrono::steady_clock::time_point last_;
    bool finished_ = false;
};

}  // namespace himalaya::app
