#pragma once
// The per-format readers and writers behind image_io.h (not installed). Writers write `temp` (the
// atomic writer's temporary file); their messages name `shown`, the user's destination.
#include <himalaya/io/image_io.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>

namespace himalaya::io::detail {

// pfm.cpp
Result<base::HostImage> read_pfm(const std::filesystem::path& path);
Status write_pfm(const std::filesystem::path& temp, const std::filesystem::path& shown, const base::HostImage& image);

// png.cpp
Result<base::HostImage> read_png(const std::filesystem::path& path);
Status write_png_image(const std::filesystem::path& temp, const std::filesystem::path& shown,
                       const base::HostImage& image);
// 8-bit rows of 1, 3 or 4 channels, `row_stride` bytes apart.
Status write_png_bytes(const std::filesystem::path& temp, const std::filesystem::path& shown, uint32_t width,
                       uint32_t height, uint32_t channels, const uint8_t* data, size_t row_stride);
// 16-bit RGB rows (host order), tagged HDR10 (cICP: BT.2020, PQ).
Status write_png_rgb16_hdr10(const std::filesystem::path& temp, const std::filesystem::path& shown, uint32_t width,
                             uint32_t height, const uint16_t* rgb);

// hdr.cpp (reading only)
Result<base::HostImage> read_hdr(const std::filesystem::path& path);

// exr.cpp
Result<base::HostImage> read_exr(const std::filesystem::path& path);
Status write_exr(const std::filesystem::path& temp, const std::filesystem::path& shown, const base::HostImage& image,
                 const WriteOptions& options);

}  // namespace himalaya::io::detail
