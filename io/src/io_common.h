#pragma once
// Helpers shared by the format files of the io module (not installed): error messages that name
// the file, the size limits every reader applies, and checked C stdio.
#include <himalaya/base/result.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

namespace himalaya::io::detail {

std::string quoted(const std::filesystem::path& path);
Error read_error(ErrorCode code, const std::filesystem::path& path, const std::string& what);
Error write_error(ErrorCode code, const std::filesystem::path& path, const std::string& what);
std::string errno_text(int error);
std::string dims_text(uint64_t width, uint64_t height);

// kFormatError when a header's size is zero or beyond what the input policy (input_policy.h)
// allows for this file's real size: checked before the pixels are allocated.
std::optional<Error> check_dimensions(const std::filesystem::path& path, uint64_t width, uint64_t height);

struct FileCloser {
    void operator()(std::FILE* file) const { std::fclose(file); }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

// Opens a regular file of at most the policy's max_file_bytes for binary reading: kNotFound when
// it does not exist, kIoError for a folder, FIFO or device (never opened: it could block).
Result<FilePtr> open_for_read(const std::filesystem::path& path);
// Opens a (temporary) file for binary writing; messages name `shown`, the user's destination.
Result<FilePtr> open_for_write(const std::filesystem::path& path, const std::filesystem::path& shown);
// Closes a written file, reporting a failed flush (e.g. a full disk).
Status close_written(FilePtr file, const std::filesystem::path& shown);
Status write_bytes(std::FILE* file, const void* data, size_t size, const std::filesystem::path& shown);

}  // namespace himalaya::io::detail
