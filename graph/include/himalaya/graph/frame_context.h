#pragma once
// GlobalUBO (Set 0 binding 0) as the shaders see it (shaders/common/bindings.glsl), and the
// per-frame context passes record against.
#include <himalaya/graph/render_graph.h>

#include <glm/glm.hpp>

#include <cmath>
#include <cstddef>
#include <cstdint>

namespace himalaya::graph {

// std140 mirror of GlobalUBO. The seed fixes two offsets: exposure in .w of the vec4 at 256, the
// debug render mode at 320.
struct alignas(16) GlobalUniforms {
    glm::mat4 view{1.0f};
    glm::mat4 projection{1.0f};
    glm::mat4 view_projection{1.0f};
    glm::mat4 inverse_view_projection{1.0f};
    glm::vec4 camera_position_and_exposure{0.0f, 0.0f, 0.0f, 1.0f};
    glm::vec4 screen_size{0.0f};
    glm::vec4 light_direction{0.0f, 1.0f, 0.0f, 0.0f};
    glm::vec4 light_color{1.0f};
    uint32_t debug_render_mode = 0;
    uint32_t feature_flags = 0;
    uint32_t frame_index = 0;
    uint32_t sample_index = 0;
    glm::vec4 environment_color{0.0f};
};
static_assert(offsetof(GlobalUniforms, camera_position_and_exposure) == 256);
static_assert(offsetof(GlobalUniforms, debug_render_mode) == 320);
static_assert(offsetof(GlobalUniforms, environment_color) == 336);
static_assert(sizeof(GlobalUniforms) == 352);

// Debug render modes (bindings.glsl); modes >= kDebugModePassthroughStart bypass exposure and ACES.
inline constexpr uint32_t kDebugModePassthroughStart = 4;

// Linear exposure multiplier of an EV value: 2^EV, computed on the CPU.
[[nodiscard]] inline float exposure_from_ev(float ev) {
    return std::exp2(ev);
}

// What a pass needs to record one frame.
struct FrameContext {
    uint32_t frame_index = 0;                            // frame-in-flight slot, 0..Context::frames_in_flight()-1
    VkDescriptorSet global_set = VK_NULL_HANDLE;         // Set 0 of this slot
    VkDescriptorSet texture_set = VK_NULL_HANDLE;        // Set 1
    VkDescriptorSet render_target_set = VK_NULL_HANDLE;  // Set 2 of this slot
    ImageId hdr_color;                                   // tonemapping source this frame
    ImageId target;                                      // swapchain image or offscreen LDR target
};

}  // namespace himalaya::graph
