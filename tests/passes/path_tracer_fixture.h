#pragma once
// The path-tracer test fixture: traces a scene on lavapipe and reads back beauty, albedo, normal.
#include <himalaya/graph/frame_resources.h>
#include <himalaya/graph/gpu_transfer.h>
#include <himalaya/passes/path_tracer_pass.h>
#include <himalaya/rhi/commands.h>
#include <himalaya/scene/builtin_scenes.h>

#include "support/gpu_fixture.h"

namespace himalaya::test {

struct PtImages {
    rhi::Image accumulation, albedo, normal;
    graph::ResourceState sa, sb, sc;
};

class ReferenceViewTest : public GpuTest {
protected:
    passes::PathTraceSettings settings_;  // what trace() uses (its seed argument wins)

    // Traces `spp` samples of `scene` at w x h and returns the three images.
    void trace(const scene::Scene& scene, uint32_t w, uint32_t h, uint32_t spp, uint32_t seed, base::HostImage* beauty,
               base::HostImage* albedo = nullptr, base::HostImage* normal = nullptr) {
        auto resources = graph::FrameResources::create(ctx());
        ASSERT_TRUE(resources) << resources.error().message;
        auto pass = passes::PathTracerPass::create(ctx(), **resources, scene);
        ASSERT_TRUE(pass) << pass.error().message;
        PtImages img;
        const VkImageUsageFlags usage = VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
        auto a = rhi::Image::create(ctx(), {w, h, VK_FORMAT_R32G32B32A32_SFLOAT, usage, "acc"});
        auto b = rhi::Image::create(ctx(), {w, h, VK_FORMAT_R16G16B16A16_SFLOAT, usage, "albedo"});
        auto c = rhi::Image::create(ctx(), {w, h, VK_FORMAT_R16G16B16A16_SFLOAT, usage, "normal"});
        ASSERT_TRUE(a && b && c);
        img.accumulation = std::move(*a);
        img.albedo = std::move(*b);
        img.normal = std::move(*c);
        auto ring = rhi::FrameRing::create(ctx());
        ASSERT_TRUE(ring);
        graph::RenderGraph graph(&ctx());
        passes::PathTraceSettings settings = settings_;
        settings.seed = seed;
        auto imported = [](const rhi::Image& i) {
            return graph::ImportedImage{i.handle(), i.view(), i.format(), i.extent()};
        };
        for (uint32_t s = 0; s < spp; ++s) {
            auto cmd = ring->begin();
            ASSERT_TRUE(cmd);
            graph.reset();
            graph::FrameContext fc;
            (*resources)->fill(fc, ring->frame_index());
            passes::PathTracerPass::Targets t;
            t.accumulation = graph.import_image("acc", imported(img.accumulation), img.sa);
            t.albedo = graph.import_image("albedo", imported(img.albedo), img.sb);
            t.normal = graph.import_image("normal", imported(img.normal), img.sc);
            (*pass)->record(graph, fc, t, scene.camera, s, settings);
            ASSERT_TRUE(graph.compile());
            graph.execute(*cmd);
            ASSERT_TRUE(ring->submit());
        }
        ASSERT_TRUE(ctx().wait_idle());
        auto read = [&](const rhi::Image& i, graph::ResourceState& st, base::HostImage* out) {
            if (!out) return;
            auto bytes = graph::download_texels(ctx(), imported(i), st);
            ASSERT_TRUE(bytes) << bytes.error().message;
            auto unpacked = graph::unpack_texels(bytes->data(), w, h, i.format());
            ASSERT_TRUE(unpacked);
            *out = std::move(*unpacked);
        };
        read(img.accumulation, img.sa, beauty);
        read(img.albedo, img.sb, albedo);
        read(img.normal, img.sc, normal);
    }
};

}  // namespace himalaya::test
