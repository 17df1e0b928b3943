#include "cli_common.h"

#include <himalaya/base/input_policy.h>
#include <himalaya/io/image_io.h>

#include <vector>

#include <unistd.h>
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <string_view>

namespace himalaya::app {

int exit_code_for(const Error& error) {
    switch (error.code) {
        case ErrorCode::kInvalidArgument:
        case ErrorCode::kNotFound:
        case ErrorCode::kIoError:
        case ErrorCode::kFormatError:
            return kExitBadInput;
        case ErrorCode::kUnsupported:
            return kExitNoDevice;
        case ErrorCode::kThresholdExceeded:
            return kExitThresholdExceeded;
        default:
            return kExitFailure;
    }
}

int report(const Error& error) {
    std::string line = error.message;
    std::replace(line.begin(), line.end(), '\n', ' ');
    line = base::printable(line);  // names read from files may hold terminal escape sequences
    std::fflush(stdout);           // what the command printed comes before its error line
    std::fprintf(stderr, "himalaya: %s\n", line.c_str());
    return exit_code_for(error);
}

Result<std::unique_ptr<rhi::Context>> make_context(const CommonOptions& options, bool swapchain) {
    rhi::ContextOptions ctx_options;
    ctx_options.device = options.device;
    ctx_options.validation = options.validation;
    ctx_options.require_swapchain = swapchain;
    // Test seam (tests/app): HIMALAYA_TEST_DEVICE_LOST_AT_SUBMIT=N makes the N-th queue submission
    // and every later one fail with VK_ERROR_DEVICE_LOST (rhi::ContextFaults).
    if (const char* text = std::getenv("HIMALAYA_TEST_DEVICE_LOST_AT_SUBMIT"); text != nullptr && *text != '\0') {
        const std::string_view s(text);
        uint64_t value = 0;
        const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
        if (ec != std::errc() || end != s.data() + s.size() || value == 0) {
            const std::string shown = base::printable(s);
            return make_error(ErrorCode::kInvalidArgument,
                              "HIMALAYA_TEST_DEVICE_LOST_AT_SUBMIT must be a positive integer, not '" + shown + "'");
        }
        ctx_options.faults.device_lost_at_submit = value;
    }
    auto ctx = rhi::Context::create(ctx_options);
    if (!ctx) {
        // No usable device (none, none matching --device, no validation layer asked for): exit 3.
        Error error = ctx.error();
        if (error.code == ErrorCode::kNotFound || error.code == ErrorCode::kInvalidArgument)
            error.code = ErrorCode::kUnsupported;
        return error;
    }
    return ctx;
}

Status check_width_and_height(bool width_given, bool height_given, const char* neither) {
    if (width_given == height_given) return {};
    return make_error(ErrorCode::kInvalidArgument,
                      std::string("--width and --height go together (give both, or neither for ") + neither + ")");
}

Status write_pq_png(const std::filesystem::path& path, uint32_t width, uint32_t height, const void* rgba16,
                    base::FileBatch* batch) {
    const auto* src = static_cast<const uint16_t*>(rgba16);
    std::vector<uint16_t> rgb(size_t(width) * height * 3);
    for (size_t i = 0; i < size_t(width) * height; ++i) {
        for (int c = 0; c < 3; ++c) rgb[i * 3 + c] = src[i * 4 + c];
    }
    return io::write_png_rgb16_hdr10(path, width, height, rgb.data(), batch);
}

std::string extension_of(const std::filesystem::path& path) {
    std::string ext = path.extension().string();
    if (!ext.empty() && ext[0] == '.') ext.erase(0, 1);
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return ext;
}

Progress::Progress(std::string label, uint64_t total, std::string unit)
    : label_(std::move(label)),
      total_(total),
      unit_(std::move(unit)),
      tty_(isatty(STDERR_FILENO) == 1),
      start_(std::chrono::steady_clock::now()),
      last_(start_) {}

void Progress::update(uint64_t done) {
    if (!tty_ || total_ == 0) return;
    const auto now = std::chrono::steady_clock::now();
    if (done < total_ && now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double rate = elapsed > 0.0 ? double(done) / elapsed : 0.0;
    const double left = rate > 0.0 ? double(total_ - std::min(done, total_)) / rate : 0.0;
    const int width = 30;
    const int filled = int(double(width) * double(std::min(done, total_)) / double(total_));
    std::string bar(size_t(filled), '#');
    bar.append(size_t(width - filled), '.');
    std::fprintf(stderr, "\r%s [%s] %llu/%llu %s  %.1f %s/s  %.1fs left ", label_.c_str(), bar.c_str(),
                 static_cast<unsigned long long>(done), static_cast<unsigned long long>(total_), unit_.c_str(), rate,
                 unit_.c_str(), left);
    std::fflush(stderr);
}

void Progress::finish() {
    if (!tty_ || finished_) return;
    finished_ = true;
    update(total_);
    std::fprintf(stderr, "\n");
}

}  // namespace himalaya::app
