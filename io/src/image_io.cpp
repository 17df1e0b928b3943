#include <himalaya/io/image_io.h>

#include <himalaya/base/atomic_file.h>
#include <himalaya/base/half.h>

#include <Iex.h>
#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputPart.h>
#include <ImfMultiPartInputFile.h>
#include <ImfOutputFile.h>
#include <ImfPartType.h>
#include <ImfStdIO.h>
#include <png.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <exception>
#include <fstream>
#include <map>
#include <memory>
#include <new>
#include <optional>
#include <system_error>
#include <utility>

namespace himalaya::io {

namespace fs = std::filesystem;

namespace {

// Largest image any reader accepts: guards allocations against crafted headers.
constexpr uint64_t kMaxDimension = 65536;
constexpr uint64_t kMaxPixels = uint64_t(1) << 28;

// ---------------------------------------------------------------------------------------------
// Shared helpers
// ---------------------------------------------------------------------------------------------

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

// kFormatError when a header's size is zero or beyond what we are willing to allocate.
std::optional<Error> check_dimensions(const fs::path& path, uint64_t width, uint64_t height) {
    if (width == 0 || height == 0) {
        return read_error(ErrorCode::kFormatError, path, "image size " + dims_text(width, height) + " is empty");
    }
    if (width > kMaxDimension || height > kMaxDimension || width * height > kMaxPixels) {
        return read_error(ErrorCode::kFormatError, path,
                          "image size " + dims_text(width, height) + " exceeds the supported maximum (" +
                              std::to_string(kMaxDimension) + " a side, " + std::to_string(kMaxPixels) + " pixels)");
    }
    return std::nullopt;
}

struct FileCloser {
    void operator()(std::FILE* file) const { std::fclose(file); }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

// Opens a file for binary reading: kNotFound when it does not exist, kIoError otherwise.
Result<FilePtr> open_for_read(const fs::path& path) {
    std::error_code ec;
    if (fs::is_directory(path, ec)) {
        return make_error(ErrorCode::kIoError, "cannot open " + quoted(path) + ": it is a folder");
    }
    errno = 0;
    std::FILE* file = std::fopen(path.c_str(), "rb");
    if (!file) {
        const int error = errno;
        const ErrorCode code = (error == ENOENT || error == ENOTDIR) ? ErrorCode::kNotFound : ErrorCode::kIoError;
        return make_error(code, "cannot open " + quoted(path) + ": " + errno_text(error));
    }
    return FilePtr(file);
}

// Opens a (temporary) file for binary writing; messages name `shown`, the user's destination.
Result<FilePtr> open_for_write(const fs::path& path, const fs::path& shown) {
    errno = 0;
    std::FILE* file = std::fopen(path.c_str(), "wb");
    if (!file) return write_error(ErrorCode::kIoError, shown, errno_text(errno));
    return FilePtr(file);
}

// Closes a written file, reporting a failed flush (e.g. a full disk).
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

enum class Format { kExr, kPfm, kPng };

Result<Format> format_of(const fs::path& path, bool writing) {
    std::string ext = path.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (ext == ".exr") return Format::kExr;
    if (ext == ".pfm") return Format::kPfm;
    if (ext == ".png") return Format::kPng;
    const std::string what = ext.empty() ? std::string("no file extension") : "unsupported extension '" + ext + "'";
    return make_error(ErrorCode::kInvalidArgument, std::string(writing ? "cannot write " : "cannot read ") +
                                                       quoted(path) + ": " + what + " (expected .exr, .pfm or .png)");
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

// Runs `body`, turning any exception (OpenEXR's Iex::BaseExc included) into an Error.
// OpenEXR's message without its leading 'Cannot read image file "<name>".' sentence (our prefix
// names the file), with a hint where the file ended early.
std::string exr_reason(std::string message) {
    const size_t quote = message.find('"');
    const size_t close = quote == std::string::npos ? quote : message.find("\". ", quote + 1);
    if (close != std::string::npos && close + 3 < message.size()) message.erase(0, close + 3);
    if (message.find("Early end of file") != std::string::npos) message += " (the file is truncated)";
    return message;
}

// `code` is the code of an exception's Error (kFormatError when reading, kIoError when writing).
template <typename T, typename Body>
Result<T> guarded(ErrorCode code, const std::string& prefix, Body&& body) {
    try {
        return body();
    } catch (const std::bad_alloc&) {
        return make_error(ErrorCode::kIoError, prefix + "out of memory");
    } catch (const Iex::BaseExc& e) {
        return make_error(code, prefix + exr_reason(e.what()));
    } catch (const std::exception& e) {
        return make_error(code, prefix + exr_reason(e.what()));
    } catch (...) {
        return make_error(ErrorCode::kInternal, prefix + "unknown exception");
    }
}

// ---------------------------------------------------------------------------------------------
// PFM
// ---------------------------------------------------------------------------------------------

bool is_pfm_space(char c) {
    return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

// Parses one whitespace-delimited header token starting at `pos` (after skipping whitespace).
std::string_view next_token(std::string_view text, size_t& pos) {
    while (pos < text.size() && is_pfm_space(text[pos])) ++pos;
    const size_t begin = pos;
    while (pos < text.size() && !is_pfm_space(text[pos])) ++pos;
    return text.substr(begin, pos - begin);
}

Result<uint64_t> parse_pfm_dimension(const fs::path& path, std::string_view token, const char* what) {
    const auto bad = [&](const std::string& why) {
        return read_error(ErrorCode::kFormatError, path,
                          std::string("bad PFM header: ") + what + " '" + std::string(token) + "' " + why);
    };
    if (token.empty()) return bad("is missing");
    if (!std::all_of(token.begin(), token.end(), [](char c) { return c >= '0' && c <= '9'; })) {
        return bad("is not a number");
    }
    if (token.size() > 9) return bad("is too large");
    uint64_t value = 0;
    std::from_chars(token.data(), token.data() + token.size(), value);
    if (value == 0) return bad("is zero");
    if (value > kMaxDimension) return bad("is too large");
    return value;
}

Result<base::HostImage> read_pfm(const fs::path& path) {
    auto opened = open_for_read(path);
    if (!opened) return opened.error();
    std::FILE* file = opened->get();

    // The header is three short text lines; 128 bytes hold any sane one.
    std::array<char, 128> head{};
    const size_t head_size = std::fread(head.data(), 1, head.size(), file);
    const std::string_view text(head.data(), head_size);
    if (head_size < 3 || text[0] != 'P' || (text[1] != 'F' && text[1] != 'f') || !is_pfm_space(text[2])) {
        return read_error(ErrorCode::kFormatError, path, "not a PFM file (it does not start with 'PF' or 'Pf')");
    }
    const uint32_t channels = text[1] == 'F' ? 3 : 1;
    size_t pos = 2;
    const std::string_view width_token = next_token(text, pos);
    const std::string_view height_token = next_token(text, pos);
    const std::string_view scale_token = next_token(text, pos);
    if (pos >= text.size()) {
        return read_error(ErrorCode::kFormatError, path, "bad PFM header: it is incomplete or too long");
    }
    auto width = parse_pfm_dimension(path, width_token, "width");
    if (!width) return width.error();
    auto height = parse_pfm_dimension(path, height_token, "height");
    if (!height) return height.error();
    if (auto error = check_dimensions(path, *width, *height)) return *error;

    float scale = 0.0f;
    const auto [scale_end, scale_error] =
        std::from_chars(scale_token.data(), scale_token.data() + scale_token.size(), scale);
    if (scale_error != std::errc() || scale_end != scale_token.data() + scale_token.size() || !std::isfinite(scale) ||
        scale == 0.0f) {
        return read_error(ErrorCode::kFormatError, path,
                          "bad PFM header: scale '" + std::string(scale_token) + "' is not a non-zero number");
    }
    const size_t data_offset = pos + 1;  // exactly one whitespace character ends the header
    const bool file_little = scale < 0.0f;
    const float magnitude = std::fabs(scale);

    const size_t value_count = size_t(*width) * size_t(*height) * channels;
    const uint64_t data_bytes = uint64_t(value_count) * 4;
    std::error_code ec;
    const uintmax_t file_size = fs::file_size(path, ec);
    if (ec) return read_error(ErrorCode::kIoError, path, ec.message());
    if (file_size < data_offset + data_bytes) {
        return read_error(ErrorCode::kFormatError, path,
                          "the file is truncated: " + dims_text(*width, *height) + " with " + std::to_string(channels) +
                              " channel(s) needs " + std::to_string(data_bytes) + " bytes of pixel data, it has " +
                              std::to_string(file_size > data_offset ? file_size - data_offset : 0));
    }

    std::vector<uint32_t> raw(value_count);
    if (std::fseek(file, long(data_offset), SEEK_SET) != 0 ||
        std::fread(raw.data(), 4, value_count, file) != value_count) {
        return read_error(ErrorCode::kIoError, path, "reading pixel data failed: " + errno_text(errno ? errno : EIO));
    }
    const bool swap = file_little != (std::endian::native == std::endian::little);

    base::HostImage image(uint32_t(*width), uint32_t(*height), channels);
    const size_t row_values = size_t(*width) * channels;
    for (uint32_t file_row = 0; file_row < image.height; ++file_row) {  // file rows run bottom to top
        const uint32_t* src = raw.data() + size_t(file_row) * row_values;
        float* dst = image.pixels.data() + size_t(image.height - 1 - file_row) * row_values;
        for (size_t i = 0; i < row_values; ++i) {
            uint32_t bits = src[i];
            if (swap) bits = __builtin_bswap32(bits);
            dst[i] = std::bit_cast<float>(bits) * magnitude;
        }
    }
    return image;
}

Status write_pfm(const fs::path& temp, const fs::path& shown, const base::HostImage& image) {
    auto opened = open_for_write(temp, shown);
    if (!opened) return opened.error();
    const std::string header = std::string(image.channels == 3 ? "PF" : "Pf") + "\n" + std::to_string(image.width) +
                               " " + std::to_string(image.height) + "\n-1.0\n";
    HIMALAYA_TRY(write_bytes(opened->get(), header.data(), header.size(), shown));
    const size_t row_values = size_t(image.width) * image.channels;
    std::vector<uint32_t> row(row_values);
    for (uint32_t file_row = 0; file_row < image.height; ++file_row) {
        const float* src = image.pixels.data() + size_t(image.height - 1 - file_row) * row_values;
        for (size_t i = 0; i < row_values; ++i) {
            uint32_t bits = std::bit_cast<uint32_t>(src[i]);
            if constexpr (std::endian::native == std::endian::big) bits = __builtin_bswap32(bits);
            row[i] = bits;
        }
        HIMALAYA_TRY(write_bytes(opened->get(), row.data(), row.size() * 4, shown));
    }
    return close_written(std::move(*opened), shown);
}

// ---------------------------------------------------------------------------------------------
// PNG (libpng reports errors by longjmp: each setjmp function below holds only trivial locals,
// and every C++ object lives in its caller)
// ---------------------------------------------------------------------------------------------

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
                   png_bytepp rows) {
    if (setjmp(png_jmpbuf(png))) return false;
    png_set_IHDR(png, info, width, height, 8, color_type, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
                 PNG_FILTER_TYPE_DEFAULT);
    png_set_sRGB_gAMA_and_cHRM(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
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

uint8_t to_unorm8(float value) {
    if (!(value > 0.0f)) return 0;  // NaN and negatives
    if (value >= 1.0f) return 255;
    return uint8_t(value * 255.0f + 0.5f);
}

Status write_png_image(const fs::path& temp, const fs::path& shown, const base::HostImage& image) {
    std::vector<uint8_t> bytes(image.pixels.size());
    std::transform(image.pixels.begin(), image.pixels.end(), bytes.begin(), to_unorm8);
    return write_png_bytes(temp, shown, image.width, image.height, image.channels, bytes.data(),
                           size_t(image.width) * image.channels);
}

// ---------------------------------------------------------------------------------------------
// OpenEXR
// ---------------------------------------------------------------------------------------------

// Where a channel of ExrInfo lives in the file.
struct ExrChannelRef {
    int part = 0;
    std::string name;  // its name within the part
};

// The layers of an open file, with the location of every channel (parallel to ExrLayer::channels).
struct ExrScan {
    ExrInfo info;
    std::vector<std::vector<ExrChannelRef>> refs;
};

std::string_view short_name(std::string_view full) {
    const size_t dot = full.rfind('.');
    return dot == std::string_view::npos ? full : full.substr(dot + 1);
}

std::string layer_label(const std::string& name) {
    return name.empty() ? "(unnamed)" : "'" + name + "'";
}

// "'ViewLayer.Combined' (R, G, B, A), (unnamed) (Y)": what a file holds, for error messages.
std::string describe_layers(const ExrInfo& info) {
    if (info.layers.empty()) return "no channels";
    std::string text;
    for (const ExrLayer& layer : info.layers) {
        if (!text.empty()) text += ", ";
        text += layer_label(layer.name) + " (";
        for (size_t i = 0; i < layer.channels.size(); ++i) {
            if (i) text += ", ";
            text += short_name(layer.channels[i]);
        }
        text += ")";
    }
    return text;
}

Result<ExrScan> scan_exr(Imf::MultiPartInputFile& file, const fs::path& path) {
    ExrScan scan;
    std::map<std::string, size_t> index;
    bool sized = false;
    const bool multi_part = file.parts() > 1;
    for (int p = 0; p < file.parts(); ++p) {
        const Imf::Header& header = file.header(p);
        if (header.hasType() && Imf::isDeepData(header.type())) continue;  // deep data has no flat image
        if (!sized) {
            const Imath::Box2i window = header.dataWindow();
            scan.info.width = uint32_t(int64_t(window.max.x) - window.min.x + 1);
            scan.info.height = uint32_t(int64_t(window.max.y) - window.min.y + 1);
            sized = true;
        }
        const std::string part_name = multi_part && header.hasName() ? header.name() : std::string();
        for (auto it = header.channels().begin(); it != header.channels().end(); ++it) {
            const std::string raw = it.name();
            std::string full = raw;
            if (!part_name.empty() && raw.rfind(part_name + ".", 0) != 0) full = part_name + "." + raw;
            const size_t dot = full.rfind('.');
            const std::string layer = dot == std::string::npos ? std::string() : full.substr(0, dot);
            auto [slot, inserted] = index.try_emplace(layer, scan.info.layers.size());
            if (inserted) {
                scan.info.layers.push_back(ExrLayer{layer, {}});
                scan.refs.emplace_back();
            }
            scan.info.layers[slot->second].channels.push_back(full);
            scan.refs[slot->second].push_back(ExrChannelRef{p, raw});
        }
    }
    if (!sized) return read_error(ErrorCode::kFormatError, path, "the file holds no flat (non-deep) image");

    // OpenEXR lists channels alphabetically; present them as R,G,B,A / X,Y,Z, then the rest.
    const auto rank = [](const std::string& full) {
        constexpr std::string_view kOrder = "RGBAXYZ";
        const std::string_view name = short_name(full);
        const size_t at = name.size() == 1 ? kOrder.find(name[0]) : std::string_view::npos;
        return at == std::string_view::npos ? kOrder.size() : at;
    };
    for (size_t l = 0; l < scan.info.layers.size(); ++l) {
        std::vector<std::pair<std::string, ExrChannelRef>> zipped;
        for (size_t c = 0; c < scan.refs[l].size(); ++c) {
            zipped.emplace_back(std::move(scan.info.layers[l].channels[c]), std::move(scan.refs[l][c]));
        }
        std::stable_sort(zipped.begin(), zipped.end(),
                         [&](const auto& a, const auto& b) { return rank(a.first) < rank(b.first); });
        for (size_t c = 0; c < zipped.size(); ++c) {
            scan.info.layers[l].channels[c] = std::move(zipped[c].first);
            scan.refs[l][c] = std::move(zipped[c].second);
        }
    }
    return scan;
}

std::optional<size_t> find_layer(const ExrInfo& info, std::string_view name) {
    for (size_t i = 0; i < info.layers.size(); ++i) {
        if (info.layers[i].name == name) return i;
    }
    return std::nullopt;
}

std::optional<size_t> find_channel(const ExrLayer& layer, char wanted) {
    for (size_t i = 0; i < layer.channels.size(); ++i) {
        const std::string_view name = short_name(layer.channels[i]);
        if (name.size() == 1 && std::toupper(static_cast<unsigned char>(name[0])) == wanted) return i;
    }
    return std::nullopt;
}

// Indices (into the layer's channels) of the channels to read, in Image order; empty if none fit.
std::vector<size_t> pick_channels(const ExrLayer& layer) {
    const auto r = find_channel(layer, 'R');
    const auto g = find_channel(layer, 'G');
    const auto b = find_channel(layer, 'B');
    if (r && g && b) {
        std::vector<size_t> picked{*r, *g, *b};
        if (const auto a = find_channel(layer, 'A')) picked.push_back(*a);
        return picked;
    }
    const auto x = find_channel(layer, 'X');
    const auto y = find_channel(layer, 'Y');
    const auto z = find_channel(layer, 'Z');
    if (x && y && z) return {*x, *y, *z};
    if (layer.channels.size() == 1) return {0};
    return {};
}

bool has_rgb(const ExrLayer& layer) {
    return find_channel(layer, 'R') && find_channel(layer, 'G') && find_channel(layer, 'B');
}

bool is_combined(const std::string& name) {
    constexpr std::string_view kSuffix = ".Combined";
    return name == "Combined" ||
           (name.size() > kSuffix.size() && name.compare(name.size() - kSuffix.size(), kSuffix.size(), kSuffix) == 0);
}

// The layer read_image reads: see its contract in image_io.h.
Result<size_t> main_layer(const ExrInfo& info, const fs::path& path) {
    const auto unnamed = find_layer(info, "");
    if (unnamed && has_rgb(info.layers[*unnamed])) return *unnamed;
    for (size_t i = 0; i < info.layers.size(); ++i) {
        if (is_combined(info.layers[i].name) && has_rgb(info.layers[i])) return i;
    }
    for (size_t i = 0; i < info.layers.size(); ++i) {
        if (has_rgb(info.layers[i])) return i;
    }
    if (unnamed) return *unnamed;
    if (info.layers.size() == 1) return size_t(0);
    return read_error(ErrorCode::kFormatError, path, "no RGB layer; the file has " + describe_layers(info));
}

Result<base::HostImage> read_scanned_layer(Imf::MultiPartInputFile& file, const ExrScan& scan, size_t layer_index,
                                           const fs::path& path) {
    const ExrLayer& layer = scan.info.layers[layer_index];
    const std::vector<size_t> picked = pick_channels(layer);
    if (picked.empty()) {
        return read_error(ErrorCode::kFormatError, path,
                          "layer " + layer_label(layer.name) +
                              " is not an image (expected channels R,G,B[,A], X,Y,Z or a single one); the file has " +
                              describe_layers(scan.info));
    }
    const auto& refs = scan.refs[layer_index];

    // All picked channels must share one data window (they may lie in several parts).
    const Imath::Box2i window = file.header(refs[picked[0]].part).dataWindow();
    const int64_t width = int64_t(window.max.x) - window.min.x + 1;
    const int64_t height = int64_t(window.max.y) - window.min.y + 1;
    if (width <= 0 || height <= 0) {
        return read_error(ErrorCode::kFormatError, path,
                          "the data window of layer " + layer_label(layer.name) + " is empty");
    }
    if (auto error = check_dimensions(path, uint64_t(width), uint64_t(height))) return *error;
    for (size_t index : picked) {
        const Imf::Header& header = file.header(refs[index].part);
        if (header.dataWindow() != window) {
            return read_error(ErrorCode::kFormatError, path,
                              "the channels of layer " + layer_label(layer.name) + " have different data windows");
        }
        const Imf::Channel* channel = header.channels().findChannel(refs[index].name);
        if (channel && (channel->xSampling != 1 || channel->ySampling != 1)) {
            return read_error(ErrorCode::kFormatError, path,
                              "channel '" + layer.channels[index] + "' is subsampled, which is unsupported");
        }
    }

    const uint32_t channels = uint32_t(picked.size());
    base::HostImage image(uint32_t(width), uint32_t(height), channels);
    const size_t x_stride = sizeof(float) * channels;
    const size_t y_stride = x_stride * size_t(width);
    std::vector<bool> done(picked.size(), false);
    for (size_t first = 0; first < picked.size(); ++first) {
        if (done[first]) continue;
        const int part_number = refs[picked[first]].part;
        Imf::FrameBuffer frame_buffer;
        for (size_t c = first; c < picked.size(); ++c) {
            if (refs[picked[c]].part != part_number) continue;
            frame_buffer.insert(refs[picked[c]].name,
                                Imf::Slice::Make(Imf::FLOAT, image.pixels.data() + c, window, x_stride, y_stride));
            done[c] = true;
        }
        Imf::InputPart part(file, part_number);
        part.setFrameBuffer(frame_buffer);
        part.readPixels(window.min.y, window.max.y);
    }
    return image;
}

// Opens an EXR file (after checking it exists and carries the OpenEXR magic number) and runs
// `body(file, scan)`, turning OpenEXR exceptions into errors that name the file.
template <typename T, typename Body>
Result<T> with_exr(const fs::path& path, Body&& body) {
    {
        auto opened = open_for_read(path);
        if (!opened) return opened.error();
        std::array<unsigned char, 4> magic{};
        const std::array<unsigned char, 4> expected{0x76, 0x2f, 0x31, 0x01};
        if (std::fread(magic.data(), 1, magic.size(), opened->get()) != magic.size() || magic != expected) {
            return read_error(ErrorCode::kFormatError, path, "not an OpenEXR file (bad magic number)");
        }
    }
    return guarded<T>(ErrorCode::kFormatError, "cannot read " + quoted(path) + ": ", [&]() -> Result<T> {
        Imf::MultiPartInputFile file(path.c_str());
        auto scan = scan_exr(file, path);
        if (!scan) return scan.error();
        return body(file, *scan);
    });
}

Result<base::HostImage> read_exr(const fs::path& path) {
    return with_exr<base::HostImage>(
        path, [&](Imf::MultiPartInputFile& file, const ExrScan& scan) -> Result<base::HostImage> {
            auto layer = main_layer(scan.info, path);
            if (!layer) return layer.error();
            return read_scanned_layer(file, scan, *layer, path);
        });
}

Status write_exr(const fs::path& temp, const fs::path& shown, const base::HostImage& image,
                 const WriteOptions& options) {
    static constexpr std::array<const char*, 1> kGray{"Y"};
    static constexpr std::array<const char*, 3> kRgb{"R", "G", "B"};
    static constexpr std::array<const char*, 4> kRgba{"R", "G", "B", "A"};
    const char* const* names = image.channels == 1 ? kGray.data() : (image.channels == 3 ? kRgb.data() : kRgba.data());

    auto written = guarded<bool>(ErrorCode::kIoError, "cannot write " + quoted(shown) + ": ", [&]() -> Result<bool> {
        const Imf::PixelType type = options.half_float ? Imf::HALF : Imf::FLOAT;
        Imf::Header header(int(image.width), int(image.height));
        for (uint32_t c = 0; c < image.channels; ++c) header.channels().insert(names[c], Imf::Channel(type));

        std::vector<uint16_t> halves;
        char* base = reinterpret_cast<char*>(const_cast<float*>(image.pixels.data()));
        size_t value_size = sizeof(float);
        if (options.half_float) {
            halves.resize(image.pixels.size());
            std::transform(image.pixels.begin(), image.pixels.end(), halves.begin(), base::float_to_half);
            base = reinterpret_cast<char*>(halves.data());
            value_size = sizeof(uint16_t);
        }
        const size_t x_stride = value_size * image.channels;
        const size_t y_stride = x_stride * image.width;
        Imf::FrameBuffer frame_buffer;
        for (uint32_t c = 0; c < image.channels; ++c) {
            frame_buffer.insert(names[c], Imf::Slice(type, base + c * value_size, x_stride, y_stride));
        }

        std::ofstream stream(temp, std::ios::binary | std::ios::trunc);
        if (!stream) return write_error(ErrorCode::kIoError, shown, errno_text(errno ? errno : EIO));
        {
            Imf::StdOFStream exr_stream(stream, shown.c_str());
            Imf::OutputFile out(exr_stream, header);
            out.setFrameBuffer(frame_buffer);
            out.writePixels(int(image.height));
        }  // the OutputFile writes its offset table here
        stream.close();
        if (!stream) return write_error(ErrorCode::kIoError, shown, errno_text(errno ? errno : EIO));
        return true;
    });
    if (!written) return written.error();
    return {};
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Public API
// ---------------------------------------------------------------------------------------------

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
    }
    return make_error(ErrorCode::kInternal, "unreachable");
}

Status write_image(const fs::path& path, const base::HostImage& image, const WriteOptions& options) {
    auto format = format_of(path, true);
    if (!format) return format.error();
    HIMALAYA_TRY(check_writable(path, image));
    switch (*format) {
        case Format::kExr:
            return base::write_file_atomically(
                path, [&](const fs::path& temp) { return write_exr(temp, path, image, options); });
        case Format::kPfm:
            if (image.channels == 4) {
                return write_error(ErrorCode::kInvalidArgument, path,
                                   "PFM stores 1 or 3 channels, the image has 4 (drop alpha first)");
            }
            return base::write_file_atomically(path,
                                               [&](const fs::path& temp) { return write_pfm(temp, path, image); });
        case Format::kPng:
            return base::write_file_atomically(
                path, [&](const fs::path& temp) { return write_png_image(temp, path, image); });
    }
    return make_error(ErrorCode::kInternal, "unreachable");
}

Status write_png_rgba8(const fs::path& path, uint32_t width, uint32_t height, const uint8_t* rgba, size_t row_stride) {
    if (width == 0 || height == 0 || !rgba) {
        return write_error(ErrorCode::kInvalidArgument, path,
                           "no pixels (" + dims_text(width, height) + (rgba ? ")" : ", null data)"));
    }
    if (row_stride < size_t(width) * 4) {
        return write_error(ErrorCode::kInvalidArgument, path,
                           "row stride " + std::to_string(row_stride) + " is below 4 x width (" +
                               std::to_string(size_t(width) * 4) + ")");
    }
    return base::write_file_atomically(
        path, [&](const fs::path& temp) { return write_png_bytes(temp, path, width, height, 4, rgba, row_stride); });
}

Result<ExrInfo> read_exr_info(const fs::path& path) {
    return with_exr<ExrInfo>(
        path, [](Imf::MultiPartInputFile&, const ExrScan& scan) -> Result<ExrInfo> { return scan.info; });
}

Result<base::HostImage> read_exr_layer(const fs::path& path, std::string_view layer) {
    return with_exr<base::HostImage>(
        path, [&](Imf::MultiPartInputFile& file, const ExrScan& scan) -> Result<base::HostImage> {
            const auto index = find_layer(scan.info, layer);
            if (!index) {
                return read_error(
                    ErrorCode::kNotFound, path,
                    "no layer " + layer_label(std::string(layer)) + "; the file has " + describe_layers(scan.info));
            }
            return read_scanned_layer(file, scan, *index, path);
        });
}

Result<DenoiseInputs> read_denoise_inputs(const fs::path& path, std::string_view view_layer) {
    return with_exr<DenoiseInputs>(
        path, [&](Imf::MultiPartInputFile& file, const ExrScan& scan) -> Result<DenoiseInputs> {
            const ExrInfo& info = scan.info;
            std::optional<std::string> prefix;  // "<view>." of the chosen Blender view layer
            if (!view_layer.empty()) {
                prefix = std::string(view_layer) + ".";
                if (!find_layer(info, *prefix + "Combined") && !find_layer(info, *prefix + "Noisy Image")) {
                    return read_error(ErrorCode::kNotFound, path,
                                      "no view layer '" + std::string(view_layer) + "' (no layer '" + *prefix +
                                          "Combined'); the file has " + describe_layers(info));
                }
            } else {
                std::vector<std::string> views;
                for (const ExrLayer& layer : info.layers) {
                    if (is_combined(layer.name)) views.push_back(layer.name.substr(0, layer.name.size() - 8));
                }
                if (views.size() > 1) {
                    std::string names;
                    for (const std::string& view : views) {
                        names += (names.empty() ? "'" : ", '") + view.substr(0, view.size() - 1) + "'";
                    }
                    return read_error(ErrorCode::kInvalidArgument, path,
                                      "it holds several view layers (" + names + "); choose one");
                }
                if (views.size() == 1) prefix = views[0];
            }

            DenoiseInputs inputs;
            if (!prefix) {  // a plain RGB(A) file
                auto layer = main_layer(info, path);
                if (!layer) return layer.error();
                auto color = read_scanned_layer(file, scan, *layer, path);
                if (!color) return color.error();
                inputs.color = std::move(*color);
                return inputs;
            }
            auto color_layer = find_layer(info, *prefix + "Noisy Image");
            if (!color_layer) color_layer = find_layer(info, *prefix + "Combined");
            auto color = read_scanned_layer(file, scan, *color_layer, path);
            if (!color) return color.error();
            inputs.color = std::move(*color);

            const auto read_aux = [&](const char* pass, base::HostImage& out) -> Status {
                const auto index = find_layer(info, *prefix + pass);
                if (!index) return {};
                auto aux = read_scanned_layer(file, scan, *index, path);
                if (!aux) return aux.error();
                if (aux->width != inputs.color.width || aux->height != inputs.color.height) {
                    return read_error(ErrorCode::kFormatError, path,
                                      "layer '" + *prefix + pass + "' is " + dims_text(aux->width, aux->height) +
                                          " but the colour is " + dims_text(inputs.color.width, inputs.color.height));
                }
                out = std::move(*aux);
                return {};
            };
            HIMALAYA_TRY(read_aux("Denoising Albedo", inputs.albedo));
            HIMALAYA_TRY(read_aux("Denoising Normal", inputs.normal));
            return inputs;
        });
}

}  // namespace himalaya::io
