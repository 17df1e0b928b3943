// Radiance RGBE (.hdr, .pic): "#?RADIANCE" / "#?RGBE" header, FORMAT=32-bit_rle_rgbe, the standard
// "-Y H +X W" orientation (row 0 at the top), flat or new-style run-length encoded scanlines.
// Reading only. EXPOSURE and COLORCORR lines are ignored: texels are read as stored.
#include "formats.h"
#include "io_common.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace himalaya::io::detail {

namespace fs = std::filesystem;

namespace {

// One header line without its '\n'; false at end of file or past 4096 characters.
bool read_line(std::FILE* file, std::string& line) {
    line.clear();
    for (int c = std::fgetc(file); c != EOF; c = std::fgetc(file)) {
        if (c == '\n') return true;
        if (line.size() >= 4096) return false;
        line.push_back(char(c));
    }
    return !line.empty();
}

float rgbe_component(uint8_t mantissa, int exponent) {
    return exponent == 0 ? 0.0f : std::ldexp((float(mantissa) + 0.5f), exponent - (128 + 8));
}

// Reads one scanline of `width` RGBE texels into `rgbe` (4 bytes a texel). False when truncated
// or malformed (`why` says which).
bool read_scanline(std::FILE* file, uint32_t width, std::vector<uint8_t>& rgbe, std::string& why) {
    uint8_t head[4];
    if (std::fread(head, 1, 4, file) != 4) {
        why = "the file is truncated";
        return false;
    }
    const bool rle = width >= 8 && width < 32768 && head[0] == 2 && head[1] == 2 && (head[2] & 0x80) == 0;
    if (!rle) {  // flat texels (old-style run lengths are not produced by any current writer)
        rgbe[0] = head[0];
        rgbe[1] = head[1];
        rgbe[2] = head[2];
        rgbe[3] = head[3];
        if (width > 1 && std::fread(rgbe.data() + 4, 4, width - 1, file) != width - 1) {
            why = "the file is truncated";
            return false;
        }
        return true;
    }
    if ((uint32_t(head[2]) << 8 | head[3]) != width) {
        why = "a scanline's length does not match the width";
        return false;
    }
    for (uint32_t channel = 0; channel < 4; ++channel) {
        uint32_t x = 0;
        while (x < width) {
            const int count_byte = std::fgetc(file);
            if (count_byte == EOF) {
                why = "the file is truncated";
                return false;
            }
            uint32_t count = uint32_t(count_byte);
            const bool run = count > 128;
            if (run) count -= 128;
            if (count == 0 || x + count > width) {
                why = "a run-length encoded scanline overruns the width";
                return false;
            }
            if (run) {
                const int value = std::fgetc(file);
                if (value == EOF) {
                    why = "the file is truncated";
                    return false;
                }
                for (uint32_t i = 0; i < count; ++i) rgbe[size_t(x + i) * 4 + channel] = uint8_t(value);
            } else {
                for (uint32_t i = 0; i < count; ++i) {
                    const int value = std::fgetc(file);
                    if (value == EOF) {
                        why = "the file is truncated";
                        return false;
                    }
                    rgbe[size_t(x + i) * 4 + channel] = uint8_t(value);
                }
            }
            x += count;
        }
    }
    return true;
}

}  // namespace

Result<base::HostImage> read_hdr(const fs::path& path) {
    auto opened = open_for_read(path);
    if (!opened) return opened.error();
    std::FILE* file = opened->get();
    std::string line;
    if (!read_line(file, line) || (line.rfind("#?RADIANCE", 0) != 0 && line.rfind("#?RGBE", 0) != 0)) {
        return read_error(ErrorCode::kFormatError, path,
                          "not a Radiance HDR file (it does not start with '#?RADIANCE')");
    }
    for (;;) {
        if (!read_line(file, line)) return read_error(ErrorCode::kFormatError, path, "the header is truncated");
        if (line.empty()) break;
        if (line.rfind("FORMAT=", 0) == 0 && line != "FORMAT=32-bit_rle_rgbe") {
            return read_error(ErrorCode::kFormatError, path,
                              "unsupported pixel format '" + line.substr(7) + "' (expected 32-bit_rle_rgbe)");
        }
    }
    if (!read_line(file, line)) return read_error(ErrorCode::kFormatError, path, "the resolution line is missing");
    unsigned long long height = 0;
    unsigned long long width = 0;
    char tail = 0;
    if (std::sscanf(line.c_str(), "-Y %llu +X %llu%c", &height, &width, &tail) != 2) {
        return read_error(
            ErrorCode::kFormatError, path,
            "unsupported resolution line '" + line.substr(0, 40) + "' (expected '-Y <height> +X <width>')");
    }
    if (auto error = check_dimensions(path, width, height)) return *error;

    base::HostImage image(uint32_t(width), uint32_t(height), 3);
    std::vector<uint8_t> rgbe(size_t(width) * 4);
    std::string why;
    for (uint32_t y = 0; y < image.height; ++y) {
        if (!read_scanline(file, image.width, rgbe, why)) {
            return read_error(ErrorCode::kFormatError, path, why + " (scanline " + std::to_string(y) + ")");
        }
        float* row = image.pixels.data() + size_t(y) * image.width * 3;
        for (uint32_t x = 0; x < image.width; ++x) {
            const uint8_t* texel = rgbe.data() + size_t(x) * 4;
            for (int c = 0; c < 3; ++c) row[size_t(x) * 3 + c] = rgbe_component(texel[c], texel[3]);
        }
    }
    return image;
}

}  // namespace himalaya::io::detail
