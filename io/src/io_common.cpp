#include "io_common.h"

#include <himalaya/base/input_policy.h>

#include <cerrno>
#include <system_error>

namespace himalaya::io::detail {

namespace fs = std::filesystem;

std::string quoted(const fs::path& path) {
    return "'" + path.string() + "'";
}

Error read_error(ErrorCode code, const fs::path& path, const std::string& what) {
    return make_error(code, "cannot read " + quoted(path) + ": " + what);
}

Error write_error(ErrorCode code, const fs::path& path, const std::string& what) {
    return make_error(code, "cannot write " + quoted(path) + ": " + what);
}

std::string errno_text(int error) {
    return std::error_code(error, std::generic_category()).message();
}

std::string dims_text(uint64_t width, uint64_t height) {
    return std::to_string(width) + "x" + std::to_string(height);
}

std::optional<Error> check_dimensions(const fs::path& path, uint64_t width, uint64_t height) {
    std::error_code ec;
    const uintmax_t size = fs::file_size(path, ec);
    const Status st = base::check_image_size(width, height, ec ? 0 : uint64_t(size), base::input_policy());
    if (!st) return read_error(ErrorCode::kFormatError, path, st.error().message);
    return std::nullopt;
}

Result<FilePtr> open_for_read(const fs::path& path) {
    auto checked = base::check_input_file(path, base::input_policy().max_file_bytes);
    if (!checked) return checked.error();
    errno = 0;
    std::FILE* file = std::fopen(path.c_str(), "rb");
    if (!file) {
        const int error = errno;
        const ErrorCode code = (error == ENOENT || error == ENOTDIR) ? ErrorCode::kNotFound : ErrorCode::kIoError;
        return make_error(code, "cannot open " + quoted(path) + ": " + errno_text(error));
    }
    return FilePtr(file);
}

Result<FilePtr> open_for_write(const fs::path& path, const fs::path& shown) {
    errno = 0;
    std::FILE* file = std::fopen(path.c_str(), "wb");
    if (!file) return write_error(ErrorCode::kIoError, shown, errno_text(errno));
    return FilePtr(file);
}

Status close_written(FilePtr file, const fs::path& shown) {
    const bool had_error = std::ferror(file.get()) != 0;
    errno = 0;
    const bool closed = std::fclose(file.release()) == 0;
    if (!closed || had_error) return write_error(ErrorCode::kIoError, shown, errno_text(errno ? errno : EIO));
    return {};
}

Status write_bytes(std::FILE* file, const void* data, size_t size, const fs::path& shown) {
    errno = 0;
    if (size != 0 && std::fwrite(data, 1, size, file) != size) {
        return write_error(ErrorCode::kIoError, shown, errno_text(errno ? errno : EIO));
    }
    return {};
}

}  // namespace himalaya::io::detail
