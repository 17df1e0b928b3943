#include <himalaya/base/atomic_file.h>

#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <exception>
#include <string>
#include <system_error>

namespace himalaya::base {

namespace {

std::filesystem::path temp_path_for(const std::filesystem::path& dest) {
    static std::atomic<uint64_t> counter{0};
    const uint64_t n = counter.fetch_add(1, std::memory_order_relaxed);
    const std::string name =
        "." + dest.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(n);
    return dest.parent_path() / name;
}

void remove_quietly(const std::filesystem::path& path) {
    std::error_code ec;
    std::filesystem::remove(path, ec);
}

}  // namespace

Status write_file_atomically(const std::filesystem::path& dest,
                             const std::function<Status(const std::filesystem::path& temp)>& writer) {
    const std::string shown = dest.string();
    if (dest.empty() || !dest.has_filename()) {
        return make_error(ErrorCode::kInvalidArgument, "cannot write '" + shown + "': not a file name");
    }
    std::error_code ec;
    if (std::filesystem::is_directory(dest, ec)) {
        return make_error(ErrorCode::kInvalidArgument, "cannot write '" + shown + "': it is a folder");
    }
    const std::filesystem::path folder = dest.has_parent_path() ? dest.parent_path() : std::filesystem::path(".");
    if (!std::filesystem::is_directory(folder, ec)) {
        return make_error(ErrorCode::kNotFound,
                          "cannot write '" + shown + "': folder '" + folder.string() + "' does not exist");
    }

    const std::filesystem::path temp = temp_path_for(dest);
    Status written;
    try {
        written = writer(temp);
    } catch (const std::exception& e) {
        written = make_error(ErrorCode::kInternal, "cannot write '" + shown + "': " + e.what());
    } catch (...) {
        written = make_error(ErrorCode::kInternal, "cannot write '" + shown + "': unknown exception");
    }
    if (!written) {
        remove_quietly(temp);
        return written;
    }
    if (!std::filesystem::exists(temp, ec)) {
        return make_error(ErrorCode::kInternal, "cannot write '" + shown + "': the writer produced no file");
    }
    std::filesystem::rename(temp, dest, ec);
    if (ec) {
        remove_quietly(temp);
        return make_error(ErrorCode::kIoError, "cannot write '" + shown + "': " + ec.message());
    }
    return {};
}

}  // namespace himalaya::base
