#pragma once
// Reading and writing images as files: OpenEXR (single-part and multilayer), PFM and PNG; Radiance
// RGBE (.hdr) for reading.
//
// Every function returns its failure as an Error whose message names the file (no exception
// escapes). Codes: kNotFound (the file does not exist), kIoError (it cannot be read or written),
// kFormatError (malformed, truncated or unsupported contents), kInvalidArgument (a bad extension,
// image or argument). Writers are atomic (see atomic_file.h): on failure the destination is left
// untouched and no temporary file remains. Readers refuse images over 65536 pixels a side or 2^28
// pixels in all (kFormatError), which guards allocations against crafted headers. All functions
// are safe to call from several threads at once on different files.
#include <himalaya/base/atomic_file.h>
#include <himalaya/base/host_image.h>
#include <himalaya/base/result.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace himalaya::io {

// Options of write_image; each has the default stated.
struct WriteOptions {
    bool half_float = false;  // EXR: store 16-bit HALF channels instead of 32-bit FLOAT (ignored otherwise)
    // When set, the file is staged in this batch and appears only at batch->commit() (a command's
    // outputs all or none); when null it is renamed into place at once.
    base::FileBatch* batch = nullptr;
};

// Reads the file chosen by its extension (.exr, .pfm, .png, .hdr; case-insensitive).
//  .exr: the main RGB(A) layer (see read_exr_layer for the channel rules): the unnamed layer if it
//        has colour channels, else a layer named "...Combined", else the first layer with R,G,B.
//  .pfm: 3 channels ('PF') or 1 ('Pf'), linear floats scaled by the header's |scale|.
//  .png: values in [0,1] exactly as stored (display-encoded: no sRGB decoding); gray → 1 channel,
//        gray+alpha and RGBA → 4, RGB → 3, palette → 3 or 4.
//  .hdr: Radiance RGBE ("-Y H +X W" orientation, flat or RLE scanlines): 3 linear channels as
//        stored (EXPOSURE lines are ignored).
// An unknown extension fails with kInvalidArgument naming the file.
Result<base::HostImage> read_image(const std::filesystem::path& path);

// Writes `image` in the format chosen by the extension (.exr, .pfm, .png; case-insensitive).
//  .exr: single-part, channels Y (1), R,G,B (3) or R,G,B,A (4), FLOAT or HALF (options), ZIP.
//  .pfm: little-endian; 1 channel ('Pf') or 3 ('PF') only.
//  .png: 8-bit with an sRGB chunk. Values are taken as already display-encoded in [0,1] (apply the
//        sRGB transfer / tonemapping first): each is clamped, scaled by 255 and rounded to nearest;
//        NaN becomes 0. 1 channel → gray, 3 → RGB, 4 → RGBA.
// An empty image, a channel count other than 1/3/4 or a pixel vector of the wrong size fails with
// kInvalidArgument.
Status write_image(const std::filesystem::path& path, const base::HostImage& image, const WriteOptions& options = {});

// Writes 8-bit RGBA rows (e.g. an R8G8B8A8_SRGB image read back from the GPU) to a PNG as-is.
// `row_stride` is the byte distance between rows (≥ 4 × width). The PNG is tagged sRGB. `batch`
// as in WriteOptions.
Status write_png_rgba8(const std::filesystem::path& path, uint32_t width, uint32_t height, const uint8_t* rgba,
                       size_t row_stride, base::FileBatch* batch = nullptr);

// Writes 16-bit RGB code values (width*height*3, row 0 at the top) to a PNG16 tagged HDR10: a cICP
// chunk for BT.2020 primaries and the PQ (SMPTE ST 2084) transfer, no sRGB chunk. `batch` as in
// WriteOptions.
Status write_png_rgb16_hdr10(const std::filesystem::path& path, uint32_t width, uint32_t height, const uint16_t* rgb,
                             base::FileBatch* batch = nullptr);

// One layer of an EXR file: channels sharing the name before their last '.'. The unnamed layer
// (channels "R", "G", ...) has an empty name. In a multi-part file a channel's full name is the
// part's name, '.', and its channel name (unless the latter already starts with the part's name).
struct ExrLayer {
    std::string name;                   // e.g. "ViewLayer.Denoising Normal", or "" for the unnamed layer
    std::vector<std::string> channels;  // full channel names, e.g. "ViewLayer.Denoising Normal.X"
};

// What an EXR file holds: the data window size of its first part and its layers in file order.
struct ExrInfo {
    uint32_t width = 0;
    uint32_t height = 0;
    std::vector<ExrLayer> layers;
};

// Lists the layers of a single-part or multi-part EXR file (reads the headers only).
Result<ExrInfo> read_exr_info(const std::filesystem::path& path);

// Reads one layer (exact name as in ExrLayer::name; "" = the unnamed layer) of its data window.
// Channels by their last name component (case-insensitive): R,G,B[,A] → 3 or 4 channels, else
// X,Y,Z → 3, else a layer of exactly one channel → 1. A missing layer fails with kNotFound, a
// layer of any other channel set with kFormatError; both messages list what the file has.
Result<base::HostImage> read_exr_layer(const std::filesystem::path& path, std::string_view layer);

// Inputs of the offline denoiser. `albedo` and `normal` are empty Images when the file lacks them.
struct DenoiseInputs {
    base::HostImage color;
    base::HostImage albedo;
    base::HostImage normal;
};

// Reads colour, albedo and normal from one EXR file:
//  - Blender multilayer (single-part dotted names or multi-part): the layers "<view>.Combined"
//    (or "<view>.Noisy Image" when present: the un-denoised beauty), "<view>.Denoising Albedo",
//    "<view>.Denoising Normal" of one view layer. `view_layer` picks it ("ViewLayer"); when empty,
//    the file must hold exactly one view layer with a Combined pass (else kInvalidArgument listing
//    them).
//  - a plain RGB(A) EXR: color as read_image reads it; albedo and normal empty.
// Each image keeps its layer's channels (color 3 or 4; Blender's albedo and normal 3). Fails with
// kFormatError when albedo or normal differ from the colour's size.
Result<DenoiseInputs> read_denoise_inputs(const std::filesystem::path& path, std::string_view view_layer = {});

}  // namespace himalaya::io
