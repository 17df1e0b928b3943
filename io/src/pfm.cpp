// PFM (portable float map): 'PF' (3 channels) or 'Pf' (1), rows bottom to top, endianness from
// the sign of the scale.
#include "formats.h"
#include "io_common.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <string_view>
#include <vector>

namespace himalaya::io::detail {

namespace fs = std::filesystem;

namespace {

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
    // Leading zeros are allowed ("0064"); the size limits are check_dimensions' to apply.
    const std::string_view digits = token.substr(std::min(token.find_first_not_of('0'), token.size()));
    if (digits.empty()) return bad("is zero");
    if (digits.size() > 9) return bad("is too large");
    uint64_t value = 0;
    std::from_chars(digits.data(), digits.data() + digits.size(), value);
    return value;
}

}  // namespace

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

}  // namespace himalaya::io::detail
