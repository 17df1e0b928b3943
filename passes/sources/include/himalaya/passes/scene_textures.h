#pragma once
// Material textures of a scene in Set 1 of the seed's model, shared by the raster and the
// path-tracing passes.
#include <himalaya/graph/frame_resources.h>
#include <himalaya/scene/scene.h>

namespace himalaya::passes {

// Uploads the scene's textures (R8G8B8A8_UNORM; shaders decode sRGB) and binds them into Set 1 at
// their Scene::textures index. When `resources` holds the same textures already (same content
// hash), nothing happens, so passes sharing one FrameResources upload them once. kUnsupported when
// the scene has more textures than Set 1 holds. Call only while no frame is in flight (scene load).
[[nodiscard]] Status bind_scene_textures(rhi::Context& ctx, graph::FrameResources& resources,
                                         const scene::Scene& scene);

}  // namespace himalaya::passes
