// PNG through libpng (errors arrive by longjmp: each setjmp function below holds only trivial
// locals, and every C++ object lives in its caller).
#include "formats.h"
#include "io_common.h"

#include <png.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace himalaya::io::detail {

namespace fs = std::filesystem;

struct PngContext {
    std::FILE* file = nullptr;
    std::array<char, 256> message{};  // the last libpng error
    int write_errno = 0;
};

[[noreturn]] void png_on_error(png_structp png, png_const_charp message) {
    auto* context = static_cast<PngContext*>(png_get_error_ptr(png));
    std::snprintf(context->message.data(), context->message.size(), "%s", message);
    png_longjmp(png, 1);
}

void png_on_warning(png_structp, png_const_charp) {}

void png_read_from_file(png_structp png, png_bytep data, size_t length) {
    auto* context = static_cast<PngContext*>(png_get_io_ptr(png));
    if (std::fread(data, 1, length, context->file) != length) png_error(png, "the file is truncated");
}

void png_write_to_file(png_structp png, png_bytep data, size_t length) {
    auto* context = static_cast<PngContext*>(png_get_io_ptr(png));
    errno = 0;
    if (std::fwrite(data, 1, length, context->file) != length) {
        context->write_errno = errno ? errno : EIO;
        png_error(png, "write failed");
    }
}

void png_flush_file(png_structp png) {
    auto* context = static_cast<PngContext*>(png_get_io_ptr(png));
    std::fflush(context->file);
}

struct PngLayout {
    png_uint_32 width = 0;
    png_uint_32 height = 0;
    int channels = 0;
    int bit_depth = 0;
    size_t row_bytes = 0;
};

// Reads the header and sets the expansions to 8/16-bit gray, RGB or RGBA. False on a libpng error.
bool png_read_layout(png_structp png, png_infop info, PngLayout* layout) {
    if (setjmp(png_jmpbuf(png))) return false;
    png_set_sig_bytes(png, 8);
    png_read_info(png, info);
    const int color_type = png_get_color_type(png, info);
    const int bit_depth = png_get_bit_depth(png, info);
    const bool has_trns = png_get_valid(png, info, PNG_INFO_tRNS) != 0;
    if (color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
    if (color_type == PNG_COLOR_TYPE_GRAY && bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
    if (has_trns) png_set_tRNS_to_alpha(png);
    const bool gray = (color_type & PNG_COLOR_MASK_COLOR) == 0;
    const bool alpha = (color_type & PNG_COLOR_MASK_ALPHA) != 0 || has_trns;
    if (gray && alpha) png_set_gray_to_rgb(png);  // gray+alpha has no Image layout: widen to RGBA
    png_set_interlace_handling(png);
    png_read_update_info(png, info);
    layout->width = png_get_image_width(png, info);
    layout->height = png_get_image_height(png, info);
    layout->channels = png_get_channels(png, info);
    layout->bit_depth = png_get_bit_depth(png, info);
    layout->row_bytes = png_get_rowbytes(png, info);
    return true;
}

bool png_read_rows(png_structp png, png_infop info, png_bytepp rows) {
    if (setjmp(png_jmpbuf(png))) return false;
    png_read_image(png, rows);
    png_read_end(png, info);
    return true;
}

struct PngReadGuard {
    png_structp png = nullptr;
    png_infop info = nullptr;
    ~PngReadGuard() { png_destroy_read_struct(&png, info ? &info : nullptr, nullptr); }
};

Result<base::HostImage> read_png(const fs::path& path) {
    auto opened = open_for_read(path);
    if (!opened) return opened.error();
    std::array<png_byte, 8> signature{};
    if (std::fread(signature.data(), 1, signature.size(), opened->get()) != signature.size() ||
        png_sig_cmp(signature.data(), 0, signature.size()) != 0) {
        return read_error(ErrorCode::kFormatError, path, "not a PNG file (bad signature)");
    }
    PngContext context;
    context.file = opened->get();
    PngReadGuard guard;
    guard.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &context, png_on_error, png_on_warning);
    if (guard.png) guard.info = png_create_info_struct(guard.png);
    if (!guard.png || !guard.info) return read_error(ErrorCode::kIoError, path, "out of memory");
    png_set_read_fn(guard.png, &context, png_read_from_file);

    PngLayout layout;
    if (!png_read_layout(guard.png, guard.info, &layout)) {
        return read_error(ErrorCode::kFormatError, path, context.message.data());
    }
    if (auto error = check_dimensions(path, layout.width, layout.height)) return *error;
    if ((layout.channels != 1 && layout.channels != 3 && layout.channels != 4) ||
        (layout.bit_depth != 8 && layout.bit_depth != 16)) {
        return read_error(ErrorCode::kFormatError, path,
                          "unsupported PNG layout (" + std::to_string(layout.channels) + " channels of " +
                              std::to_string(layout.bit_depth) + " bits)");
    }
    std::vector<png_byte> data(layout.row_bytes * layout.height);
    std::vector<png_bytep> rows(layout.height);
    for (png_uint_32 y = 0; y < layout.height; ++y) rows[y] = data.data() + size_t(y) * layout.row_bytes;
    if (!png_read_rows(guard.png, guard.info, rows.data())) {
        return read_error(ErrorCode::kFormatError, path, context.message.data());
    }

    base::HostImage image(layout.width, layout.height, uint32_t(layout.channels));
    const size_t row_values = size_t(layout.width) * uint32_t(layout.channels);
    for (png_uint_32 y = 0; y < layout.height; ++y) {
        const png_byte* src = rows[y];
        float* dst = image.pixels.data() + size_t(y) * row_values;
        if (layout.bit_depth == 8) {
            for (size_t i = 0; i < row_values; ++i) dst[i] = float(src[i]) / 255.0f;
        } else {
            for (size_t i = 0; i < row_values; ++i) {
                dst[i] = float((unsigned(src[2 * i]) << 8) | src[2 * i + 1]) / 65535.0f;
            }
        }
    }
    return image;
}

bool png_write_all(png_structp png, png_infop info, png_uint_32 width, png_uint_32 height, int color_type,
                   png_bytepp rows, int bit_depth = 8, bool hdr10 = false) {
    if (setjmp(png_jmpbuf(png))) return false;
    png_set_IHDR(png, info, width, height, bit_depth, color_type, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
                 PNG_FILTER_TYPE_DEFAULT);
    if (hdr10) {
        // cICP (PNG 3rd edition): BT.2020 primaries (9), PQ transfer (16), RGB (0), full range (1).
        static png_byte cicp_data[4] = {9, 16, 0, 1};
        png_unknown_chunk chunk{};
        std::memcpy(chunk.name, "cICP", 5);
        chunk.data = cicp_data;
        chunk.size = sizeof(cicp_data);
        chunk.location = PNG_HAVE_IHDR;
        png_set_keep_unknown_chunks(png, PNG_HANDLE_CHUNK_ALWAYS, reinterpret_cast<png_const_bytep>("cICP"), 1);
        png_set_unknown_chunks(png, info, &chunk, 1);
    } else {
        png_set_sRGB_gAMA_and_cHRM(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
    }
    png_write_info(png, info);
    png_write_image(png, rows);
    png_write_end(png, info);
    return true;
}

struct PngWriteGuard {
    png_structp png = nullptr;
    png_infop info = nullptr;
    ~PngWriteGuard() { png_destroy_write_struct(&png, info ? &info : nullptr); }
};

// Writes 8-bit rows of 1, 3 or 4 channels to `temp`; messages name `shown`.
Status write_png_bytes(const fs::path& temp, const fs::path& shown, uint32_t width, uint32_t height, uint32_t channels,
                       const uint8_t* data, size_t row_stride) {
    auto opened = open_for_write(temp, shown);
    if (!opened) return opened.error();
    PngContext context;
    context.file = opened->get();
    {
        PngWriteGuard guard;
        guard.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &context, png_on_error, png_on_warning);
        if (guard.png) guard.info = png_create_info_struct(guard.png);
        if (!guard.png || !guard.info) return write_error(ErrorCode::kIoError, shown, "out of memory");
        png_set_write_fn(guard.png, &context, png_write_to_file, png_flush_file);
        std::vector<png_bytep> rows(height);
        for (uint32_t y = 0; y < height; ++y) rows[y] = const_cast<png_bytep>(data + size_t(y) * row_stride);
        const int color_type =
            channels == 1 ? PNG_COLOR_TYPE_GRAY : (channels == 3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_RGBA);
        if (!png_write_all(guard.png, guard.info, width, height, color_type, rows.data())) {
            const std::string what = context.write_errno ? errno_text(context.write_errno) : context.message.data();
            return write_error(ErrorCode::kIoError, shown, what);
        }
    }
    return close_written(std::move(*opened), shown);
}

Status write_png_rgb16_hdr10(const fs::path& temp, const fs::path& shown, uint32_t width, uint32_t height,
                             const uint16_t* rgb) {
    auto opened = open_for_write(temp, shown);
    if (!opened) return opened.error();
    PngContext context;
    context.file = opened->get();
    {
        PngWriteGuard guard;
        guard.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &context, png_on_error, png_on_warning);
        if (guard.png) guard.info = png_create_info_struct(guard.png);
        if (!guard.png || !guard.info) return write_error(ErrorCode::kIoError, shown, "out of memory");
        png_set_write_fn(guard.png, &context, png_write_to_file, png_flush_file);
        std::vector<uint8_t> big_endian(size_t(width) * height * 6);
        for (size_t i = 0; i < size_t(width) * height * 3; ++i) {
            big_endian[2 * i] = uint8_t(rgb[i] >> 8);
            big_endian[2 * i + 1] = uint8_t(rgb[i] & 0xff);
        }
        std::vector<png_bytep> rows(height);
        for (uint32_t y = 0; y < height; ++y) rows[y] = big_endian.data() + size_t(y) * width * 6;
        if (!png_write_all(guard.png, guard.info, width, height, PNG_COLOR_TYPE_RGB, rows.data(), 16, true)) {
            const std::string what = context.write_errno ? errno_text(context.write_errno) : context.message.data();
            return write_error(ErrorCode::kIoError, shown, what);
        }
    }
    return close_written(std::move(*opened), shown);
}

uint8_t to_unorm8(float value) {
    if (!(value > 0.0f)) return 0;  // NaN and negatives
    if (value >= 1.0f) return 255;
    return uint8_t(std::lround(value * 255.0f));
}

Status write_png_image(const fs::path& temp, const fs::path& shown, const base::HostImage& image) {
    std::vector<uint8_t> bytes(image.pixels.size());
    std::transform(image.pixels.begin(), image.pixels.end(), bytes.begin(), to_unorm8);
    return write_png_bytes(temp, shown, image.width, image.height, image.channels, bytes.data(),
                           size_t(image.width) * image.channels);
}

}  // namespace himalaya::io::detail
