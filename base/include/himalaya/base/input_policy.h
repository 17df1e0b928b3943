#pragma once
// What Himalaya is willing to read from files it did not write: resource limits that bound the
// memory and time a small hostile file can cost, checked against the file's real size before any
// allocation, and the rules on which files a scene may name. One policy for the whole process;
// docs/reliability.md lists the limits, what each guards and how to raise them.
//
// Threading: input_policy() and set_input_policy() may be called from any thread (a mutex guards
// the policy); readers take a copy when they start, so a change applies to the next read.
#include <himalaya/base/result.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace himalaya::base {

struct InputPolicy {
    // Largest file any reader opens (images, weights, glTF and its buffers). HIMALAYA_MAX_FILE_BYTES.
    uint64_t max_file_bytes = uint64_t(4) << 30;
    // Largest image side and pixel count a decoder allocates. HIMALAYA_MAX_IMAGE_SIDE, _PIXELS.
    uint64_t max_image_side = 65536;
    uint64_t max_image_pixels = uint64_t(1) << 28;
    // An image above small_image_pixels must not decode to more than this many pixels per byte of
    // its file (zlib's best is ~1032:1 on bytes, i.e. ~170 pixels per byte for half RGB): a header
    // claiming a huge image with no data behind it is refused before allocating.
    // HIMALAYA_MAX_PIXELS_PER_BYTE, HIMALAYA_SMALL_IMAGE_PIXELS.
    uint64_t max_pixels_per_byte = 1024;
    uint64_t small_image_pixels = uint64_t(1) << 20;
    // glTF: most elements in one accessor, and in all primitives of a scene after instancing.
    // HIMALAYA_MAX_ACCESSOR_COUNT, HIMALAYA_MAX_SCENE_VERTICES.
    uint64_t max_accessor_count = uint64_t(1) << 24;
    uint64_t max_scene_vertices = uint64_t(1) << 26;
    // Largest weights (.tza) file. HIMALAYA_MAX_WEIGHT_BYTES.
    uint64_t max_weight_bytes = uint64_t(1) << 30;
    // glTF buffer and image URIs may name files outside the scene's folder (absolute paths,
    // "../"). Off by default; the CLI's --allow-absolute-paths turns it on.
    bool allow_paths_outside_scene = false;
};

// The process's policy (the defaults above until set_input_policy is called).
[[nodiscard]] InputPolicy input_policy();
void set_input_policy(const InputPolicy& policy);

// Reads the HIMALAYA_MAX_* variables named above into `policy`; kInvalidArgument naming the
// variable for a value that is not a positive integer.
[[nodiscard]] Status apply_policy_environment(InputPolicy& policy);

// Checks that `path` names a regular file (not a folder, FIFO, device or socket: those could block
// or never end) of at most `max_bytes` bytes, and returns its size. `what` names the file in
// messages ("weights file"; empty: the quoted path alone). kNotFound when it does not exist, kIoError for a non-regular
// file, kFormatError for one over the limit (naming the limit and its variable `limit_name`).
[[nodiscard]] Result<uint64_t> check_input_file(const std::filesystem::path& path, uint64_t max_bytes,
                                                std::string_view what = {},
                                                std::string_view limit_name = "HIMALAYA_MAX_FILE_BYTES");

// kFormatError unless width x height lies within the policy's side, pixel and pixels-per-byte
// limits for a file of `file_bytes` bytes. The message starts with "image size WxH".
[[nodiscard]] Status check_image_size(uint64_t width, uint64_t height, uint64_t file_bytes, const InputPolicy& policy);

// kInvalidArgument unless `file` lies inside `folder` (after resolving "..", "." and symbolic
// links) or the policy allows paths outside the scene. `uri` is what the scene wrote, for messages.
[[nodiscard]] Status check_inside_folder(const std::filesystem::path& file, const std::filesystem::path& folder,
                                         std::string_view uri, const InputPolicy& policy);

// `text` made safe to print on a terminal: control characters (C0, DEL and UTF-8-encoded C1,
// which start escape sequences) become '?'; other bytes, UTF-8 included, are kept. For names read
// from files (EXR layers, tensors, glTF objects) before they reach a message.
[[nodiscard]] std::string printable(std::string_view text);

}  // namespace himalaya::base
