// The format-neutral entry points: the format is chosen by the file extension.
#include <himalaya/io/image_io.h>

#include "formats.h"
#include "io_common.h"

#include <himalaya/base/atomic_file.h>

#include <algorithm>
#include <cctype>
#include <string>

namespace himalaya::io {

namespace fs = std::filesystem;
using namespace detail;

namespace {

enum class Format { kExr, kPfm, kPng, kHdr };

Result<Format> format_of(const fs::path& path, bool writing) {
    std::string ext = path.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (ext == ".exr") return Format::kExr;
    if (ext == ".pfm") return Format::kPfm;
    if (ext == ".png") return Format::kPng;
    if (ext == ".hdr" && !writing) return Format::kHdr;
    if (ext == ".hdr") {
        return make_error(ErrorCode::kInvalidArgument,
                          "cannot write " + quoted(path) + ": Radiance .hdr is read-only here (write .exr instead)");
    }
    const std::string what = ext.empty() ? std::string("no file extension") : "unsupported extension '" + ext + "'";
    return make_error(ErrorCode::kInvalidArgument,
                      std::string(writing ? "cannot write " : "cannot read ") + quoted(path) + ": " + what +
                          (writing ? " (expected .exr, .pfm or .png)" : " (expected .exr, .pfm, .png or .hdr)"));
}

// kInvalidArgument unless the image is non-empty, has 1/3/4 channels and a matching pixel vector.
Status check_writable(const fs::path& path, const base::HostImage& image) {
    if (image.width == 0 || image.height == 0) {
        return write_error(ErrorCode::kInvalidArgument, path,
                           "the image is empty (" + dims_text(image.width, image.height) + ")");
    }
    if (image.channels != 1 && image.channels != 3 && image.channels != 4) {
        return write_error(ErrorCode::kInvalidArgument, path,
                           "the image has " + std::to_string(image.channels) + " channels (expected 1, 3 or 4)");
    }
    const size_t expected = image.pixel_count() * image.channels;
    if (image.pixels.size() != expected) {
        return write_error(ErrorCode::kInvalidArgument, path,
                           "the image holds " + std::to_string(image.pixels.size()) + " floats but " +
                               dims_text(image.width, image.height) + "x" + std::to_string(image.channels) + " needs " +
                               std::to_string(expected));
    }
    return {};
}

// Writes through `batch` when given (staged until its commit), else atomically at once.
Status write_through(const fs::path& path, base::FileBatch* batch, const base::FileWriter& writer) {
    return batch != nullptr ? batch->write(path, writer) : base::write_file_atomically(path, writer);
}

}  // namespace

Result<base::HostImage> read_image(const fs::path& path) {
    auto format = format_of(path, false);
    if (!format) return format.error();
    switch (*format) {
        case Format::kExr:
            return read_exr(path);
        case Format::kPfm:
            return read_pfm(path);
        case Format::kPng:
            return read_png(path);
        case Format::kHdr:
            return read_hdr(path);
    }
    return make_error(ErrorCode::kInternal, "unreachable");
}

Status write_image(const fs::path& path, const base::HostImage& image, const WriteOptions& options) {
    auto format = format_of(path, true);
    if (!format) return format.error();
    HIMALAYA_TRY(check_writable(path, image));
    switch (*format) {
        case Format::kExr:
            return write_through(path, options.batch,
                                 [&](const fs::path& temp) { return write_exr(temp, path, image, options); });
        case Format::kPfm:
            if (image.channels == 4) {
                return write_error(ErrorCode::kInvalidArgument, path,
                                   "PFM stores 1 or 3 channels, the image has 4 (drop alpha first)");
            }
            return write_through(path, options.batch,
                                 [&](const fs::path& temp) { return write_pfm(temp, path, image); });
        case Format::kPng:
            return write_through(path, options.batch,
                                 [&](const fs::path& temp) { return write_png_image(temp, path, image); });
        case Format::kHdr:
            break;  // refused by format_of
    }
    return make_error(ErrorCode::kInternal, "unreachable");
}

Status write_png_rgb16_hdr10(const fs::path& path, uint32_t width, uint32_t height, const uint16_t* rgb,
                             base::FileBatch* batch) {
    if (width == 0 || height == 0 || !rgb) {
        return write_error(ErrorCode::kInvalidArgument, path,
                           "no pixels (" + dims_text(width, height) + (rgb ? ")" : ", null data)"));
    }
    return write_through(path, batch, [&](const fs::path& temp) {
        return detail::write_png_rgb16_hdr10(temp, path, width, height, rgb);
    });
}

Status write_png_rgba8(const fs::path& path, uint32_t width, uint32_t height, const uint8_t* rgba, size_t row_stride,
                       base::FileBatch* batch) {
    if (width == 0 || height == 0 || !rgba) {
        return write_error(ErrorCode::kInvalidArgument, path,
                           "no pixels (" + dims_text(width, height) + (rgba ? ")" : ", null data)"));
    }
    if (row_stride < size_t(width) * 4) {
        return write_error(ErrorCode::kInvalidArgument, path,
                           "row stride " + std::to_string(row_stride) + " is below 4 x width (" +
                               std::to_string(size_t(width) * 4) + ")");
    }
    return write_through(path, batch, [&](const fs::path& temp) {
        return write_png_bytes(temp, path, width, height, 4, rgba, row_stride);
    });
}

}  // namespace himalaya::io
