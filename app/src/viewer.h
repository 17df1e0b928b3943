#pragma once
// himalaya view: a GLFW window with a swapchain, the Renderer of `himalaya render`, camera controls
// (orbit, fly, focus), a Dear ImGui panel for every runtime parameter and statistic, drag-and-drop
// of glTF files and PNG screenshots. Controls and flags: docs/viewer.md.
//
// Threading: everything runs on the calling (main) thread, which GLFW requires; the Denoiser's
// worker stays inside the Renderer.
#include <himalaya/renderer/frame_loop.h>
#include <himalaya/renderer/renderer.h>
#include "cli_common.h"
#include "render_args.h"

#include <himalaya/rhi/swapchain.h>

#include <optional>
#include <string>

namespace himalaya::app {

struct ViewerOptions {
    std::string scene = "cornell";  // cornell, furnace or a .gltf/.glb file
    EnvironmentArgs env;            // --env: a lat-long map lighting the scene
    renderer::RenderSettings settings;
    uint32_t width = 1280;  // initial window size in pixels
    uint32_t height = 720;
    bool ui = true;  // false: no panel (screenshots never contain it anyway)
    VkPresentModeKHR present_mode = VK_PRESENT_MODE_FIFO_KHR;
    rhi::SwapchainHdr hdr = rhi::SwapchainHdr::kOff;  // HDR presentation where the surface offers it
    // Scripted runs: render this many frames, then save `screenshot` (if set) and exit; 0 = until
    // the renderer has finished (converged, final denoise shown). Unset: run until the window closes.
    std::optional<uint64_t> frames;
    std::string screenshot;  // also the file F12 writes; empty = a time-stamped name in the working folder
    // Test hook (hidden flag): resize the window to width x height before frame `frame`.
    struct TestResize {
        uint32_t width = 0;
        uint32_t height = 0;
        uint64_t frame = 0;
    };
    std::optional<TestResize> test_resize;
};

// Opens the window and runs until it closes (or the scripted frames are done). Fails with one line
// suggesting `himalaya render` when there is no display. Any validation message seen makes it fail.
[[nodiscard]] Status run_viewer(const ViewerOptions& options, const CommonOptions& common);

// The camera controls, free of any window system. Angles in radians, distances in scene units.
class CameraController {
public:
    // Rotates the position around the target (yaw about `up`, pitch towards it, kept off the pole).
    static scene::Camera orbit(const scene::Camera& camera, float yaw, float pitch);
    // Moves the position towards the target by `factor` of the distance (< 1 closer).
    static scene::Camera dolly(const scene::Camera& camera, float factor);
    // Turns the view direction around the position (fly mode); the target follows.
    static scene::Camera look(const scene::Camera& camera, float yaw, float pitch);
    // Moves position and target by `local` = (right, up, forward) in scene units.
    static scene::Camera translate(const scene::Camera& camera, const glm::vec3& local);
    // Looks at the centre of `bounds` from the current direction, at a distance that frames it.
    static scene::Camera focus(const scene::Camera& camera, const scene::Aabb& bounds);
};

}  // namespace himalaya::app
