#include <himalaya/passes/scene_textures.h>

#include <himalaya/graph/gpu_transfer.h>

namespace himalaya::passes {

Status bind_scene_textures(rhi::Context& ctx, graph::FrameResources& resources, const scene::Scene& scene) {
    if (scene.textures.size() > resources.layouts().texture_array_size) {
        return make_error(ErrorCode::kUnsupported, "scene '" + scene.name + "' has " +
                                                       std::to_string(scene.textures.size()) +
                                                       " textures; this device supports " +
                                                       std::to_string(resources.layouts().texture_array_size));
    }
    uint64_t key = 1469598103934665603ull;  // FNV-1a over sizes and texels
    auto mix = [&key](uint64_t v) { key = (key ^ v) * 1099511628211ull; };
    mix(scene.textures.size());
    for (const scene::Texture& tex : scene.textures) {
        mix(tex.width);
        mix(tex.height);
        mix(uint64_t(tex.wrap_u) | uint64_t(tex.wrap_v) << 4 | uint64_t(tex.nearest) << 8);
        for (uint8_t b : tex.rgba8) mix(b);
    }
    if (key == resources.textures_key()) return {};
    std::vector<rhi::Image> textures;
    std::vector<graph::FrameResources::TextureSampling> sampling;
    const auto address = [](scene::TextureWrap wrap) {
        switch (wrap) {
            case scene::TextureWrap::kClampToEdge:
                return VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE;
            case scene::TextureWrap::kMirroredRepeat:
                return VK_SAMPLER_ADDRESS_MODE_MIRRORED_REPEAT;
            case scene::TextureWrap::kRepeat:
                break;
        }
        return VK_SAMPLER_ADDRESS_MODE_REPEAT;
    };
    for (const scene::Texture& tex : scene.textures) {
        sampling.push_back(
            {tex.nearest ? VK_FILTER_NEAREST : VK_FILTER_LINEAR, address(tex.wrap_u), address(tex.wrap_v)});
        base::HostImage img(tex.width, tex.height, 4);
        for (size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = float(tex.rgba8[i]) / 255.0f;
        graph::ResourceState state;
        auto gpu = graph::upload_image(ctx, img, VK_FORMAT_R8G8B8A8_UNORM, VK_IMAGE_USAGE_SAMPLED_BIT, state,
                                       tex.name.c_str(), graph::Use::kSampledAllShaders);
        if (!gpu) return gpu.error();
        textures.push_back(std::move(*gpu));
    }
    return resources.adopt_textures(std::move(textures), key, sampling);
}

}  // namespace himalaya::passes
