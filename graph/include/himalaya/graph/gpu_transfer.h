#pragma once
// Moving images between CPU and GPU outside the frame loop (CLI, tests, scene load), through a
// one-time submit whose barriers the render graph derives.
#include <himalaya/base/host_image.h>
#include <himalaya/graph/render_graph.h>
#include <himalaya/rhi/buffer.h>
#include <himalaya/rhi/image.h>

#include <cstddef>
#include <vector>

namespace himalaya::graph {

// Converts the RGB(A) floats of `image` to the texel layout of `format` (R32G32B32A32_SFLOAT,
// R16G16B16A16_SFLOAT, R8G8B8A8_UNORM/SRGB: bytes stored as-is from [0,1]); alpha = 1 if absent.
[[nodiscard]] Result<std::vector<std::byte>> pack_texels(const base::HostImage& image, VkFormat format);
// The inverse: 4 channels.
[[nodiscard]] Result<base::HostImage> unpack_texels(const std::byte* data, uint32_t width, uint32_t height,
                                                    VkFormat format);

// Creates a GPU image of `format` holding `image` (usage gets TRANSFER_DST added). Without
// `first_use` it is left in TRANSFER_DST layout; with it, the submission ends with the transition
// to that use. `state` records where it is. `depth` > 1 makes a 3D image of image.height / depth
// rows and `depth` slices (the host image's rows are the slices' rows, slice after slice).
[[nodiscard]] Result<rhi::Image> upload_image(rhi::Context& ctx, const base::HostImage& image, VkFormat format,
                                              VkImageUsageFlags usage, ResourceState& state, const char* name,
                                              std::optional<Use> first_use = std::nullopt, uint32_t depth = 1);
// Copies raw bytes into an existing image (sizes must match the image's texel size).
[[nodiscard]] Status upload_texels(rhi::Context& ctx, const ImportedImage& image, std::span<const std::byte> texels,
                                   ResourceState& state, std::optional<Use> first_use = std::nullopt);
// Creates a device-local buffer holding `data` (usage gets TRANSFER_DST added). The upload
// submission ends with a barrier that makes the data visible to `first_use`, so passes that only
// read it need no further barrier; `state` records that.
[[nodiscard]] Result<rhi::Buffer> upload_buffer(rhi::Context& ctx, std::span<const std::byte> data,
                                                VkBufferUsageFlags usage, Use first_use, ResourceState& state,
                                                const char* name);

// Reads back the texels of `image` (needs TRANSFER_SRC usage), tightly packed.
[[nodiscard]] Result<std::vector<std::byte>> download_texels(rhi::Context& ctx, const ImportedImage& image,
                                                             ResourceState& state);

}  // namespace himalaya::graph
