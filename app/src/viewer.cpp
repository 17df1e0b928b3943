#include "viewer.h"

#include <himalaya/graph/gpu_transfer.h>
#include <himalaya/io/image_io.h>
#include <himalaya/rhi/commands.h>
#include <himalaya/rhi/image.h>
#include <himalaya/rhi/swapchain.h>

#include <vulkan/vulkan.h>
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_vulkan.h>
#include <imgui.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <glm/gtc/matrix_transform.hpp>
#include <thread>

namespace himalaya::app {

// ---------------------------------------------------------------------------------------------
// Camera controls

namespace {

// The output transform a swapchain color space needs.
passes::OutputTransform output_transform_for(VkColorSpaceKHR space) {
    if (space == VK_COLOR_SPACE_HDR10_ST2084_EXT) return passes::OutputTransform::kPq;
    if (space == VK_COLOR_SPACE_EXTENDED_SRGB_LINEAR_EXT) return passes::OutputTransform::kScRgb;
    return passes::OutputTransform::kSrgb;
}

}  // namespace

namespace {

glm::vec3 rotate_about(const glm::vec3& v, const glm::vec3& axis, float angle) {
    return glm::vec3(glm::rotate(glm::mat4(1.0f), angle, glm::normalize(axis)) * glm::vec4(v, 0.0f));
}

// Keeps a direction at least ~1 degree away from +-up, so look-at never degenerates.
glm::vec3 pitch_clamped(const glm::vec3& dir, const glm::vec3& up, const glm::vec3& right, float pitch) {
    const glm::vec3 turned = rotate_about(dir, right, pitch);
    const float cos_up = glm::dot(glm::normalize(turned), glm::normalize(up));
    return std::abs(cos_up) > 0.9998f ? dir : turned;
}

}  // namespace

scene::Camera CameraController::orbit(const scene::Camera& camera, float yaw, float pitch) {
    scene::Camera c = camera;
    glm::vec3 offset = camera.position - camera.target;
    offset = rotate_about(offset, camera.up, yaw);
    const glm::vec3 right = glm::normalize(glm::cross(-offset, camera.up));
    offset = pitch_clamped(offset, camera.up, right, pitch);
    c.position = camera.target + offset;
    return c;
}

scene::Camera CameraController::dolly(const scene::Camera& camera, float factor) {
    scene::Camera c = camera;
    const glm::vec3 offset = camera.position - camera.target;
    const float distance = glm::length(offset);
    const float next = std::max(distance * factor, 1e-3f);
    c.position = camera.target + offset * (next / std::max(distance, 1e-6f));
    return c;
}

scene::Camera CameraController::look(const scene::Camera& camera, float yaw, float pitch) {
    scene::Camera c = camera;
    glm::vec3 dir = camera.target - camera.position;
    const float distance = glm::length(dir);
    dir = rotate_about(dir, camera.up, yaw);
    const glm::vec3 right = glm::normalize(glm::cross(dir, camera.up));
    dir = pitch_clamped(dir, camera.up, right, pitch);
    c.target = camera.position + glm::normalize(dir) * distance;
    return c;
}

scene::Camera CameraController::translate(const scene::Camera& camera, const glm::vec3& local) {
    scene::Camera c = camera;
    const glm::vec3 delta = camera.right() * local.x + glm::normalize(camera.up) * local.y + camera.forward() * local.z;
    c.position += delta;
    c.target += delta;
    return c;
}

scene::Camera CameraController::focus(const scene::Camera& camera, const scene::Aabb& bounds) {
    if (!(bounds.min.x <= bounds.max.x)) return camera;  // empty scene
    scene::Camera c = camera;
    const glm::vec3 center = 0.5f * (bounds.min + bounds.max);
    const float radius = std::max(0.5f * glm::length(bounds.max - bounds.min), 1e-3f);
    const float half_fov = glm::radians(std::clamp(camera.vertical_fov_degrees, 1.0f, 170.0f)) * 0.5f;
    const float distance = radius / std::sin(half_fov);
    c.target = center;
    c.position = center - camera.forward() * distance;
    c.far_plane = std::max(camera.far_plane, distance + 2.0f * radius);
    return c;
}

// ---------------------------------------------------------------------------------------------
// The viewer

namespace {

constexpr const char* kDebugModes[] = {"0 full PBR",
                                       "1 diffuse only",
                                       "2 specular only",
                                       "3 indirect only",
                                       "4 normal (passthrough)",
                                       "5 metallic (passthrough)",
                                       "6 roughness (passthrough)",
                                       "7 AO (passthrough)"};
constexpr const char* kBackends[] = {"atrous", "unet", "oidn"};
constexpr const char* kDenoiseDevices[] = {"auto", "gpu", "cpu"};
constexpr VkPresentModeKHR kPresentModes[] = {VK_PRESENT_MODE_FIFO_KHR, VK_PRESENT_MODE_MAILBOX_KHR,
                                              VK_PRESENT_MODE_IMMEDIATE_KHR};
constexpr size_t kFrameHistory = 120;

std::string g_glfw_error;  // last GLFW error text (GLFW reports errors through a C callback)

void on_glfw_error(int code, const char* description) {
    g_glfw_error = std::string(description ? description : "unknown") + " (GLFW error " + std::to_string(code) + ")";
}

void on_imgui_vk_result(VkResult result) {
    if (result != VK_SUCCESS) spdlog::error("Dear ImGui Vulkan backend: {}", vk_result_name(result));
}

Error no_display(const std::string& why) {
    return make_error(ErrorCode::kUnsupported,
                      "no display for the viewer (" + why + "); use `himalaya render` to render to a file instead");
}

std::string default_screenshot_name() {
    const std::time_t now = std::time(nullptr);
    std::tm local{};
    localtime_r(&now, &local);
    char buf[64];
    std::strftime(buf, sizeof buf, "himalaya-%Y%m%d-%H%M%S.png", &local);
    return buf;
}

std::string format_bytes(uint64_t bytes) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f MiB", double(bytes) / (1024.0 * 1024.0));
    return buf;
}

// GLFW window + Vulkan surface, destroyed in the right order.
struct Window {
    GLFWwindow* window = nullptr;
    VkInstance instance = VK_NULL_HANDLE;
    VkSurfaceKHR surface = VK_NULL_HANDLE;
    ~Window() {
        if (surface) vkDestroySurfaceKHR(instance, surface, nullptr);
        if (window) glfwDestroyWindow(window);
    }
};

struct GlfwSession {
    ~GlfwSession() { glfwTerminate(); }
};

class Viewer {
public:
    Viewer(const ViewerOptions& options, rhi::Context& ctx) : options_(options), ctx_(ctx) {}
    ~Viewer();

    [[nodiscard]] Status init(scene::Scene scene);
    [[nodiscard]] Status run();

private:
    [[nodiscard]] Status init_imgui();
    [[nodiscard]] Status create_framebuffers();
    void destroy_framebuffers();
    [[nodiscard]] Status rebuild_swapchain(VkExtent2D extent);
    [[nodiscard]] Status render_frame();
    [[nodiscard]] Status save_screenshot(const std::filesystem::path& path);
    [[nodiscard]] Status apply_test_resize();
    void handle_input(float dt);
    void handle_drops();
    void build_panel();
    void update_stats(double now, double dt);
    void set_message(std::string text, bool error) {
        message_ = std::move(text);
        message_is_error_ = error;
        if (error) spdlog::warn("{}", message_);
    }

    static void on_drop(GLFWwindow* window, int count, const char** paths);
    static void on_scroll(GLFWwindow* window, double x, double y);

    ViewerOptions options_;
    rhi::Context& ctx_;
    Window window_;
    std::unique_ptr<rhi::Swapchain> swapchain_;
    std::unique_ptr<renderer::Renderer> renderer_;
    std::unique_ptr<renderer::FrameLoop> loop_;
    std::vector<graph::ResourceState> image_states_;
    rhi::Image shot_target_;
    graph::ResourceState shot_state_;
    VkPresentModeKHR present_mode_ = VK_PRESENT_MODE_FIFO_KHR;
    VkExtent2D window_extent_{};  // framebuffer size the swapchain was last built for
    bool swapchain_dirty_ = false;

    // Dear ImGui
    bool imgui_ = false;
    bool imgui_glfw_ = false;
    VkRenderPass render_pass_ = VK_NULL_HANDLE;
    VkDescriptorPool descriptor_pool_ = VK_NULL_HANDLE;
    std::vector<VkFramebuffer> framebuffers_;
    bool show_panel_ = true;

    // Input
    double last_x_ = 0.0, last_y_ = 0.0;
    bool dragging_ = false;
    std::array<bool, GLFW_KEY_LAST + 1> key_down_{};
    double scroll_ = 0.0;
    std::vector<std::string> dropped_;
    scene::Camera camera_;

    // Statistics
    uint64_t frames_ = 0;
    std::array<float, kFrameHistory> frame_ms_{};
    size_t frame_cursor_ = 0;
    double rate_start_time_ = 0.0;
    uint32_t rate_start_samples_ = 0;
    uint32_t rate_last_samples_ = 0;
    double samples_per_second_ = 0.0;

    // Panel state
    std::string message_;
    bool message_is_error_ = false;
    bool screenshot_pending_ = false;
    std::array<char, 512> weights_buf_{};
};

Viewer::~Viewer() {
    (void)ctx_.wait_idle();
    if (imgui_) ImGui_ImplVulkan_Shutdown();
    if (imgui_glfw_) ImGui_ImplGlfw_Shutdown();
    if (ImGui::GetCurrentContext()) ImGui::DestroyContext();
    destroy_framebuffers();
    if (render_pass_) vkDestroyRenderPass(ctx_.device(), render_pass_, nullptr);
    if (descriptor_pool_) vkDestroyDescriptorPool(ctx_.device(), descriptor_pool_, nullptr);
    renderer_.reset();
    shot_target_.reset();
    loop_.reset();
    swapchain_.reset();
    ctx_.collect();
}

Status Viewer::init(scene::Scene scene) {
    glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
    glfwWindowHint(GLFW_RESIZABLE, GLFW_TRUE);
    const std::string title = "himalaya view: " + options_.scene;
    window_.window = glfwCreateWindow(int(options_.width), int(options_.height), title.c_str(), nullptr, nullptr);
    if (!window_.window) return no_display("cannot create a window: " + g_glfw_error);
    window_.instance = ctx_.instance();
    const VkResult surface_result = glfwCreateWindowSurface(ctx_.instance(), window_.window, nullptr, &window_.surface);
    if (surface_result != VK_SUCCESS) return vk_error("glfwCreateWindowSurface (" + g_glfw_error + ")", surface_result);
    glfwSetWindowUserPointer(window_.window, this);
    glfwSetDropCallback(window_.window, &Viewer::on_drop);
    glfwSetScrollCallback(window_.window, &Viewer::on_scroll);  // before ImGui, which chains it

    int fb_w = 0, fb_h = 0;
    glfwGetFramebufferSize(window_.window, &fb_w, &fb_h);
    present_mode_ = options_.present_mode;
    window_extent_ = {uint32_t(std::max(fb_w, 1)), uint32_t(std::max(fb_h, 1))};
    auto swapchain = rhi::Swapchain::create(ctx_, {window_.surface, window_extent_, present_mode_, 0, options_.hdr});
    if (!swapchain) return swapchain.error();
    swapchain_ = std::move(*swapchain);
    if (swapchain_->present_mode() != present_mode_) {
        set_message(
            std::string("present mode ") + rhi::present_mode_name(present_mode_) + " is not supported; using fifo",
            false);
        present_mode_ = swapchain_->present_mode();
    }
    image_states_.resize(swapchain_->image_count());

    // A UNORM swapchain makes the tonemapping pass encode sRGB itself; an HDR color space (only
    // when asked with --hdr and offered by the surface) selects the matching output transform.
    renderer::RenderSettings settings = options_.settings;
    settings.tonemap.output = output_transform_for(swapchain_->color_space());
    if (options_.hdr != rhi::SwapchainHdr::kOff && settings.tonemap.output == passes::OutputTransform::kSrgb) {
        set_message("the surface offers no HDR color space: presenting SDR", false);
    }
    if (settings.tonemap.output != passes::OutputTransform::kSrgb &&
        settings.tonemap.op == passes::TonemapOperator::kLut) {
        settings.tonemap.op = passes::TonemapOperator::kNone;  // an OCIO view encodes for an SDR display
    }
    auto renderer =
        renderer::Renderer::create(ctx_, std::move(scene), swapchain_->format(), swapchain_->extent(), settings);
    if (!renderer) return renderer.error();
    renderer_ = std::move(*renderer);
    camera_ = renderer_->camera();
    auto loop = renderer::FrameLoop::create(ctx_);
    if (!loop) return loop.error();
    loop_ = std::move(*loop);

    const std::string& weights = options_.settings.denoiser.weights;
    std::copy_n(weights.begin(), std::min(weights.size(), weights_buf_.size() - 1), weights_buf_.begin());
    if (options_.ui) HIMALAYA_TRY(init_imgui());
    return {};
}

Status Viewer::init_imgui() {
    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    ImGuiIO& io = ImGui::GetIO();
    io.IniFilename = nullptr;  // no imgui.ini next to the user's files
    ImGui::StyleColorsDark();
    if (!ImGui_ImplGlfw_InitForVulkan(window_.window, true)) {
        return make_error(ErrorCode::kInternal, "Dear ImGui: GLFW backend initialization failed");
    }
    imgui_glfw_ = true;

    // Dear ImGui 1.86 draws inside a VkRenderPass. The graph has already moved the image to
    // COLOR_ATTACHMENT_OPTIMAL with the barrier for LOAD, so the pass keeps that layout.
    VkAttachmentDescription attachment{};
    attachment.format = swapchain_->format();
    attachment.samples = VK_SAMPLE_COUNT_1_BIT;
    attachment.loadOp = VK_ATTACHMENT_LOAD_OP_LOAD;
    attachment.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
    attachment.stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
    attachment.stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
    attachment.initialLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
    attachment.finalLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
    VkAttachmentReference ref{0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
    VkSubpassDescription subpass{};
    subpass.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
    subpass.colorAttachmentCount = 1;
    subpass.pColorAttachments = &ref;
    VkRenderPassCreateInfo rp_info{VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO};
    rp_info.attachmentCount = 1;
    rp_info.pAttachments = &attachment;
    rp_info.subpassCount = 1;
    rp_info.pSubpasses = &subpass;
    HIMALAYA_VK(vkCreateRenderPass(ctx_.device(), &rp_info, nullptr, &render_pass_));

    VkDescriptorPoolSize pool_size{VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 4};
    VkDescriptorPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    pool_info.flags = VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT;
    pool_info.maxSets = 4;
    pool_info.poolSizeCount = 1;
    pool_info.pPoolSizes = &pool_size;
    HIMALAYA_VK(vkCreateDescriptorPool(ctx_.device(), &pool_info, nullptr, &descriptor_pool_));

    ImGui_ImplVulkan_InitInfo info{};
    info.Instance = ctx_.instance();
    info.PhysicalDevice = ctx_.physical_device();
    info.Device = ctx_.device();
    info.QueueFamily = ctx_.queue_family();
    info.Queue = ctx_.queue();
    info.PipelineCache = ctx_.pipeline_cache();
    info.DescriptorPool = descriptor_pool_;
    info.Subpass = 0;
    info.MinImageCount = 2;
    // Vertex buffers rotate per draw; one more than the frames in flight is never still in use.
    info.ImageCount = ctx_.frames_in_flight() + 1;
    info.MSAASamples = VK_SAMPLE_COUNT_1_BIT;
    info.CheckVkResultFn = &on_imgui_vk_result;
    if (!ImGui_ImplVulkan_Init(&info, render_pass_)) {
        return make_error(ErrorCode::kInternal, "Dear ImGui: Vulkan backend initialization failed");
    }
    imgui_ = true;
    HIMALAYA_TRY(rhi::one_time_submit(ctx_, [](VkCommandBuffer cmd) { ImGui_ImplVulkan_CreateFontsTexture(cmd); }));
    ImGui_ImplVulkan_DestroyFontUploadObjects();
    return create_framebuffers();
}

Status Viewer::create_framebuffers() {
    if (!render_pass_) return {};
    for (uint32_t i = 0; i < swapchain_->image_count(); ++i) {
        VkImageView view = swapchain_->view(i);
        VkFramebufferCreateInfo info{VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO};
        info.renderPass = render_pass_;
        info.attachmentCount = 1;
        info.pAttachments = &view;
        info.width = swapchain_->extent().width;
        info.height = swapchain_->extent().height;
        info.layers = 1;
        VkFramebuffer fb = VK_NULL_HANDLE;
        HIMALAYA_VK(vkCreateFramebuffer(ctx_.device(), &info, nullptr, &fb));
        framebuffers_.push_back(fb);
    }
    return {};
}

void Viewer::destroy_framebuffers() {
    for (VkFramebuffer fb : framebuffers_) vkDestroyFramebuffer(ctx_.device(), fb, nullptr);
    framebuffers_.clear();
}

Status Viewer::rebuild_swapchain(VkExtent2D extent) {
    HIMALAYA_TRY(ctx_.wait_idle());
    destroy_framebuffers();
    HIMALAYA_TRY(swapchain_->recreate(extent, present_mode_));
    window_extent_ = extent;
    image_states_.assign(swapchain_->image_count(), {});
    HIMALAYA_TRY(create_framebuffers());
    // Same size (present-mode change): a no-op that keeps the accumulation.
    HIMALAYA_TRY(renderer_->resize(swapchain_->extent()));
    swapchain_dirty_ = false;
    return {};
}

void Viewer::on_drop(GLFWwindow* window, int count, const char** paths) {
    auto* self = static_cast<Viewer*>(glfwGetWindowUserPointer(window));
    for (int i = 0; i < count; ++i) self->dropped_.emplace_back(paths[i]);
}

void Viewer::on_scroll(GLFWwindow* window, double /*x*/, double y) {
    auto* self = static_cast<Viewer*>(glfwGetWindowUserPointer(window));
    if (self->imgui_ && ImGui::GetIO().WantCaptureMouse) return;
    self->scroll_ += y;
}

void Viewer::handle_drops() {
    if (dropped_.empty()) return;
    std::vector<std::string> paths;
    paths.swap(dropped_);
    for (const std::string& path : paths) {
        const std::string ext = extension_of(path);
        if (ext != "gltf" && ext != "glb") {
            set_message("dropped '" + path + "': only .gltf and .glb files can be loaded", true);
            continue;
        }
        auto scene = scene::load_scene(path);
        if (!scene) {
            set_message(scene.error().message, true);
            continue;
        }
        const Status st = renderer_->set_scene(std::move(*scene));
        if (!st) {
            set_message("loading '" + path + "': " + st.error().message, true);
            continue;
        }
        camera_ = renderer_->camera();
        set_message("loaded " + path, false);
        glfwSetWindowTitle(window_.window, ("himalaya view: " + path).c_str());
        break;
    }
}

void Viewer::handle_input(float dt) {
    GLFWwindow* w = window_.window;
    const bool mouse_free = !imgui_ || !ImGui::GetIO().WantCaptureMouse;
    const bool keys_free = !imgui_ || !ImGui::GetIO().WantCaptureKeyboard;
    auto pressed = [&](int key) {  // edge: went down this frame
        const bool down = glfwGetKey(w, key) == GLFW_PRESS;
        const bool edge = down && !key_down_[size_t(key)];
        key_down_[size_t(key)] = down;
        return edge && keys_free;
    };

    scene::Camera cam = camera_;
    double x = 0.0, y = 0.0;
    glfwGetCursorPos(w, &x, &y);
    const bool left = glfwGetMouseButton(w, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS;
    const bool right = glfwGetMouseButton(w, GLFW_MOUSE_BUTTON_RIGHT) == GLFW_PRESS;
    if ((left || right) && (dragging_ || mouse_free)) {
        if (dragging_) {
            const float dx = float(x - last_x_) * 0.005f;
            const float dy = float(y - last_y_) * 0.005f;
            if (dx != 0.0f || dy != 0.0f) {
                cam = left ? CameraController::orbit(cam, -dx, -dy) : CameraController::look(cam, -dx, -dy);
            }
        }
        dragging_ = true;
    } else {
        dragging_ = false;
    }
    last_x_ = x;
    last_y_ = y;
    if (scroll_ != 0.0) {
        cam = CameraController::dolly(cam, float(std::pow(0.9, scroll_)));
        scroll_ = 0.0;
    }
    if (keys_free) {
        const scene::Aabb& b = renderer_->scene().bounds;
        const float size = b.min.x <= b.max.x ? glm::length(b.max - b.min) : 1.0f;
        float speed = 0.5f * size * dt;
        if (glfwGetKey(w, GLFW_KEY_LEFT_SHIFT) == GLFW_PRESS) speed *= 4.0f;
        glm::vec3 move(0.0f);
        if (glfwGetKey(w, GLFW_KEY_W) == GLFW_PRESS) move.z += 1.0f;
        if (glfwGetKey(w, GLFW_KEY_S) == GLFW_PRESS) move.z -= 1.0f;
        if (glfwGetKey(w, GLFW_KEY_D) == GLFW_PRESS) move.x += 1.0f;
        if (glfwGetKey(w, GLFW_KEY_A) == GLFW_PRESS) move.x -= 1.0f;
        if (glfwGetKey(w, GLFW_KEY_E) == GLFW_PRESS) move.y += 1.0f;
        if (glfwGetKey(w, GLFW_KEY_Q) == GLFW_PRESS) move.y -= 1.0f;
        if (move != glm::vec3(0.0f)) cam = CameraController::translate(cam, move * speed);
    }
    if (pressed(GLFW_KEY_F)) cam = CameraController::focus(cam, renderer_->scene().bounds);
    if (pressed(GLFW_KEY_C)) cam = renderer_->scene().camera;
    if (pressed(GLFW_KEY_R)) renderer_->reset_accumulation();
    if (pressed(GLFW_KEY_TAB)) show_panel_ = !show_panel_;
    if (pressed(GLFW_KEY_F12)) screenshot_pending_ = true;
    if (pressed(GLFW_KEY_ESCAPE)) glfwSetWindowShouldClose(w, GLFW_TRUE);
    camera_ = cam;
    renderer_->set_camera(camera_);  // resets the accumulation only when the camera changed
}

void Viewer::update_stats(double now, double dt) {
    if (renderer_->settings().tonemap.auto_exposure.enabled) {
        renderer::RenderSettings s = renderer_->settings();  // temporal adaptation follows real time
        s.tonemap.auto_exposure.frame_seconds = float(std::clamp(dt, 0.0, 0.25));
        renderer_->set_settings(s);
    }
    frame_ms_[frame_cursor_] = float(dt * 1000.0);
    frame_cursor_ = (frame_cursor_ + 1) % kFrameHistory;
    const uint32_t samples = renderer_->stats().sample_count;
    if (samples < rate_last_samples_) {  // accumulation restarted
        rate_start_time_ = now;
        rate_start_samples_ = samples;
    }
    rate_last_samples_ = samples;
    if (now - rate_start_time_ >= 0.5) {
        samples_per_second_ = double(samples - rate_start_samples_) / (now - rate_start_time_);
        rate_start_time_ = now;
        rate_start_samples_ = samples;
    }
}

void Viewer::build_panel() {
    ImGui_ImplVulkan_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    if (show_panel_) {
        ImGui::SetNextWindowPos(ImVec2(8, 8), ImGuiCond_FirstUseEver);
        ImGui::SetNextWindowSize(ImVec2(420, 0), ImGuiCond_FirstUseEver);
        ImGui::Begin("Himalaya", &show_panel_);
        ImGui::PushItemWidth(200.0f);
        renderer::RenderSettings s = renderer_->settings();
        const renderer::RendererStats stats = renderer_->stats();

        if (ImGui::CollapsingHeader("Rendering", ImGuiTreeNodeFlags_DefaultOpen)) {
            int mode = s.mode == renderer::RenderMode::kPathTracing ? 0 : 1;
            ImGui::RadioButton("path tracing", &mode, 0);
            ImGui::SameLine();
            ImGui::RadioButton("raster", &mode, 1);
            s.mode = mode == 0 ? renderer::RenderMode::kPathTracing : renderer::RenderMode::kRaster;
            ImGui::SliderFloat("exposure (EV)", &s.ev, -10.0f, 10.0f, "%.2f");
            ImGui::Text("multiplier: x%.4g", double(std::exp2(s.ev)));
            int debug = int(std::min<uint32_t>(s.debug_render_mode, 7));
            ImGui::Combo("debug mode", &debug, kDebugModes, IM_ARRAYSIZE(kDebugModes));
            s.debug_render_mode = uint32_t(debug);
            int target = int(s.target_samples);
            if (ImGui::InputInt("target samples", &target, 64, 1024)) s.target_samples = uint32_t(std::max(target, 0));
            ImGui::TextDisabled("0 = unlimited");
            int bounces = int(s.path_tracing.max_bounces);
            if (ImGui::SliderInt("max bounces", &bounces, 1, 32)) s.path_tracing.max_bounces = uint32_t(bounces);
            if (ImGui::Button("Reset accumulation")) renderer_->reset_accumulation();
            int pm = 0;
            for (int i = 0; i < 3; ++i) {
                if (kPresentModes[i] == present_mode_) pm = i;
            }
            const char* pm_names[] = {"fifo (vsync)", "mailbox", "immediate"};
            if (ImGui::Combo("present mode", &pm, pm_names, 3) && kPresentModes[pm] != present_mode_) {
                if (swapchain_->supports(kPresentModes[pm])) {
                    present_mode_ = kPresentModes[pm];
                    swapchain_dirty_ = true;
                } else {
                    set_message(std::string("present mode ") + rhi::present_mode_name(kPresentModes[pm]) +
                                    " is not supported by this surface",
                                true);
                }
            }
        }
        if (ImGui::CollapsingHeader("Display", ImGuiTreeNodeFlags_DefaultOpen)) {
            passes::TonemapSettings& t = s.tonemap;
            // The analytic operators, and "ocio" when an OpenColorIO LUT was baked (--ocio-*).
            const size_t analytic = passes::kTonemapOperators.size();
            const char* names[passes::kTonemapOperators.size() + 1];
            int current = 0;
            for (size_t i = 0; i < analytic; ++i) {
                names[i] = passes::tonemap_operator_name(passes::kTonemapOperators[i]);
                if (passes::kTonemapOperators[i] == t.op) current = int(i);
            }
            names[analytic] = "ocio";
            if (t.op == passes::TonemapOperator::kLut) current = int(analytic);
            if (ImGui::Combo("tone mapper", &current, names, int(analytic) + (t.lut ? 1 : 0))) {
                t.op = size_t(current) < analytic ? passes::kTonemapOperators[size_t(current)]
                                                  : passes::TonemapOperator::kLut;
            }
            if (t.lut) ImGui::TextDisabled("%s", t.lut->description.c_str());
            if (t.op == passes::TonemapOperator::kAgx) {
                bool punchy = t.agx_look == passes::AgxLook::kPunchy;
                ImGui::Checkbox("punchy look", &punchy);
                t.agx_look = punchy ? passes::AgxLook::kPunchy : passes::AgxLook::kNone;
            }
            if (t.op == passes::TonemapOperator::kReinhard) {
                ImGui::SliderFloat("white point", &t.reinhard_white, 0.5f, 64.0f, "%.2f", ImGuiSliderFlags_Logarithmic);
                t.reinhard_white = std::max(t.reinhard_white, 0.01f);
            }
            ImGui::Checkbox("dither (8-bit targets)", &t.dither);
            passes::AutoExposureSettings& ae = t.auto_exposure;
            ImGui::Checkbox("auto exposure (EV above = compensation)", &ae.enabled);
            if (ae.enabled) {
                int key = ae.percentile_key ? 1 : 0;
                const char* keys[] = {"log-average", "percentile"};
                ImGui::Combo("key", &key, keys, 2);
                ae.percentile_key = key == 1;
                if (ae.percentile_key) ImGui::SliderFloat("percentile", &ae.percentile, 0.01f, 0.99f, "%.2f");
                ImGui::SliderFloat("adaptation (1/s)", &ae.adaptation_rate, 0.0f, 10.0f, "%.2f");
                ImGui::TextDisabled("0 = instant");
            }
        }
        if (ImGui::CollapsingHeader("Denoising", ImGuiTreeNodeFlags_DefaultOpen)) {
            ImGui::Checkbox("denoise", &s.denoise_enabled);
            ImGui::SameLine();
            ImGui::Checkbox("show denoised", &s.show_denoised);
            ImGui::Checkbox("auto denoise", &s.auto_denoise);
            int interval = int(s.auto_denoise_interval);
            if (ImGui::InputInt("every N samples", &interval, 8, 64))
                s.auto_denoise_interval = uint32_t(std::max(interval, 1));
            int backend = 0;
            for (int i = 0; i < 3; ++i) {
                if (s.denoiser.name == kBackends[i]) backend = i;
            }
            if (ImGui::Combo("backend", &backend, kBackends, IM_ARRAYSIZE(kBackends)))
                s.denoiser.name = kBackends[backend];
            int device = 0;
            for (int i = 0; i < 3; ++i) {
                if (s.denoiser.device == kDenoiseDevices[i]) device = i;
            }
            if (ImGui::Combo("device", &device, kDenoiseDevices, IM_ARRAYSIZE(kDenoiseDevices)))
                s.denoiser.device = kDenoiseDevices[device];
            ImGui::TextDisabled("auto: the GPU for unet and atrous on a GPU device; gpu: unet, atrous");
            if (ImGui::InputText("weights", weights_buf_.data(), weights_buf_.size(),
                                 ImGuiInputTextFlags_EnterReturnsTrue)) {
                s.denoiser.weights = weights_buf_.data();
            }
            ImGui::TextDisabled(".tza file or folder (unet); Enter applies");
            if (ImGui::Button("Denoise now")) renderer_->request_manual_denoise();
            ImGui::Text("state: %s, shown: %s", denoise::denoise_state_name(stats.denoise_state),
                        renderer::display_source_name(stats.source));
            if (stats.denoised_sample_count > 0) ImGui::Text("denoised image: %u spp", stats.denoised_sample_count);
            const auto& t = stats.denoise_timings;
            if (stats.denoise_device == "gpu") {
                ImGui::Text("running on the GPU: %.2f ms GPU time, result after %.1f ms", t.filter_ms, t.total_ms);
                ImGui::Text("GPU memory: %s", format_bytes(stats.denoise_memory_bytes).c_str());
            } else {
                ImGui::Text("last: readback wait %.1f ms, filter %.1f ms, upload %.1f ms", t.readback_wait_ms,
                            t.filter_ms, t.upload_ms);
                ImGui::Text("staging memory: %s%s", format_bytes(stats.denoise_memory_bytes).c_str(),
                            stats.denoise_device.empty() ? "" : " (on the CPU)");
            }
            if (!stats.denoise_error.empty()) {
                ImGui::PushTextWrapPos(0.0f);
                ImGui::TextColored(ImVec4(1.0f, 0.4f, 0.4f, 1.0f), "denoiser error: %s", stats.denoise_error.c_str());
                ImGui::PopTextWrapPos();
            }
        }
        if (ImGui::CollapsingHeader("Statistics", ImGuiTreeNodeFlags_DefaultOpen)) {
            if (s.mode == renderer::RenderMode::kPathTracing) {
                ImGui::Text("samples: %u / %u%s", stats.sample_count, s.target_samples,
                            stats.converged ? " (converged)" : "");
                ImGui::Text("samples/s: %.1f", samples_per_second_);
            }
            float sum = 0.0f;
            for (float v : frame_ms_) sum += v;
            const float avg = sum / float(kFrameHistory);
            char overlay[48];
            std::snprintf(overlay, sizeof overlay, "avg %.2f ms (%.0f fps)", double(avg),
                          avg > 0.0f ? 1000.0 / double(avg) : 0.0);
            ImGui::PlotLines("frame time", frame_ms_.data(), int(kFrameHistory), int(frame_cursor_), overlay, 0.0f,
                             FLT_MAX, ImVec2(0, 50));
            ImGui::Text("size: %ux%u, %s", swapchain_->extent().width, swapchain_->extent().height,
                        rhi::present_mode_name(swapchain_->present_mode()));
            ImGui::Text("device: %s", ctx_.info().name.c_str());
            if (ctx_.validation_message_count() > 0) {
                ImGui::TextColored(ImVec4(1.0f, 0.4f, 0.4f, 1.0f), "validation messages: %u",
                                   ctx_.validation_message_count());
            }
        }
        if (ImGui::CollapsingHeader("Camera and scene", ImGuiTreeNodeFlags_DefaultOpen)) {
            if (ImGui::Button("Focus (F)")) camera_ = CameraController::focus(camera_, renderer_->scene().bounds);
            ImGui::SameLine();
            if (ImGui::Button("Scene camera (C)")) camera_ = renderer_->scene().camera;
            ImGui::SameLine();
            if (ImGui::Button("Screenshot (F12)")) screenshot_pending_ = true;
            ImGui::TextDisabled("left drag: orbit, right drag + WASD/QE: fly, wheel: dolly");
            ImGui::TextDisabled("drop a .gltf/.glb file on the window to load it");
        }
        if (!message_.empty()) {
            ImGui::Separator();
            ImGui::PushTextWrapPos(0.0f);
            if (message_is_error_) {
                ImGui::TextColored(ImVec4(1.0f, 0.4f, 0.4f, 1.0f), "%s", message_.c_str());
            } else {
                ImGui::TextUnformatted(message_.c_str());
            }
            ImGui::PopTextWrapPos();
        }
        ImGui::PopItemWidth();
        ImGui::End();
        renderer_->set_settings(s);
        renderer_->set_camera(camera_);
    }
    ImGui::Render();
}

Status Viewer::render_frame() {
    const uint32_t slot = loop_->next_slot();
    // The slot's acquire semaphore may be reused only once its previous submission completed.
    HIMALAYA_TRY(loop_->wait_for_next_slot());
    auto acquired = swapchain_->acquire(slot);
    if (!acquired) return acquired.error();
    if (!acquired->has_value()) {
        swapchain_dirty_ = true;
        return {};
    }
    const rhi::AcquiredImage image = **acquired;
    graph::ResourceState& state = image_states_.at(image.index);
    state = graph::swapchain_acquire_state();
    const VkExtent2D extent = swapchain_->extent();
    renderer::FrameHooks hooks;
    hooks.target = [&](graph::RenderGraph& graph) -> std::optional<graph::ImageId> {
        return graph.import_image("swapchain", {image.image, image.view, swapchain_->format(), extent}, state,
                                  {false, VK_IMAGE_LAYOUT_PRESENT_SRC_KHR});
    };
    if (imgui_)
        hooks.after = [&](graph::RenderGraph& graph, std::optional<graph::ImageId> target) {
            VkFramebuffer fb = framebuffers_.at(image.index);
            VkRenderPass rp = render_pass_;
            graph.add_pass("Dear ImGui")
                .use(*target, graph::Use::kColorAttachmentReadWrite)
                .execute([fb, rp, extent](VkCommandBuffer c) {
                    VkRenderPassBeginInfo begin{VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO};
                    begin.renderPass = rp;
                    begin.framebuffer = fb;
                    begin.renderArea = {{0, 0}, extent};
                    vkCmdBeginRenderPass(c, &begin, VK_SUBPASS_CONTENTS_INLINE);
                    ImGui_ImplVulkan_RenderDrawData(ImGui::GetDrawData(), c);
                    vkCmdEndRenderPass(c);
                });
        };
    VkSemaphoreSubmitInfo wait{VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO};
    wait.semaphore = image.acquired;
    wait.stageMask = VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT;
    hooks.waits.push_back(wait);
    VkSemaphoreSubmitInfo present{VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO};
    present.semaphore = image.present;
    present.stageMask = VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT;
    hooks.signals.push_back(present);
    HIMALAYA_TRY(loop_->run(*renderer_, hooks));
    auto presented = swapchain_->present(image);
    if (!presented) return presented.error();
    if (!*presented) swapchain_dirty_ = true;
    ++frames_;
    return {};
}

// Renders one frame into an offscreen image of the swapchain's format (never with the panel) and
// writes it as PNG. The window misses that one present.
Status Viewer::save_screenshot(const std::filesystem::path& path) {
    if (renderer_->settings().tonemap.output != passes::OutputTransform::kSrgb) {
        return make_error(ErrorCode::kUnsupported, "screenshots need an SDR swapchain (start without --hdr)");
    }
    const VkExtent2D extent = renderer_->extent();
    const VkFormat format = swapchain_->format();
    if (!shot_target_.valid() || shot_target_.extent().width != extent.width ||
        shot_target_.extent().height != extent.height) {
        auto image = rhi::Image::create(
            ctx_, {extent.width, extent.height, format,
                   VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT, "screenshot"});
        if (!image) return image.error();
        shot_target_ = std::move(*image);
        shot_state_ = {};
    }
    const graph::ImportedImage imported{shot_target_.handle(), shot_target_.view(), format, extent};
    renderer::FrameHooks hooks;
    hooks.target = [&](graph::RenderGraph& graph) -> std::optional<graph::ImageId> {
        return graph.import_image("screenshot", imported, shot_state_, {false, std::nullopt});
    };
    auto value = loop_->run(*renderer_, hooks);
    if (!value) return value.error();
    HIMALAYA_TRY(ctx_.wait(*value));
    auto bytes = graph::download_texels(ctx_, imported, shot_state_);
    if (!bytes) return bytes.error();
    auto* rgba = reinterpret_cast<uint8_t*>(bytes->data());
    if (format == VK_FORMAT_B8G8R8A8_SRGB || format == VK_FORMAT_B8G8R8A8_UNORM) {
        for (size_t i = 0; i + 3 < bytes->size(); i += 4) std::swap(rgba[i], rgba[i + 2]);
    }
    return io::write_png_rgba8(path, extent.width, extent.height, rgba, size_t(extent.width) * 4);
}

Status Viewer::apply_test_resize() {
    const auto& r = *options_.test_resize;
    glfwSetWindowSize(window_.window, int(r.width), int(r.height));
    // The window system applies it asynchronously; scripted runs need it in effect before going on.
    const double deadline = glfwGetTime() + 5.0;
    int w = 0, h = 0;
    while (glfwGetTime() < deadline) {
        glfwWaitEventsTimeout(0.02);
        glfwGetFramebufferSize(window_.window, &w, &h);
        if (uint32_t(w) == r.width && uint32_t(h) == r.height) return {};
    }
    return make_error(ErrorCode::kInternal, "--test-resize: the window is " + std::to_string(w) + "x" +
                                                std::to_string(h) + " after asking for " + std::to_string(r.width) +
                                                "x" + std::to_string(r.height));
}

Status Viewer::run() {
    double last_time = glfwGetTime();
    rate_start_time_ = last_time;
    bool resized = !options_.test_resize.has_value();
    while (!glfwWindowShouldClose(window_.window)) {
        glfwPollEvents();
        if (options_.test_resize && !resized && frames_ >= options_.test_resize->frame) {
            HIMALAYA_TRY(apply_test_resize());
            resized = true;
        }
        int fb_w = 0, fb_h = 0;
        glfwGetFramebufferSize(window_.window, &fb_w, &fb_h);
        if (fb_w == 0 || fb_h == 0) {  // minimized: nothing to present, keep the accumulation
            glfwWaitEventsTimeout(0.1);
            continue;
        }
        // Compared with the size asked for, not the surface's extent, so a window system that
        // reports a different current extent does not rebuild every frame.
        if (swapchain_dirty_ || uint32_t(fb_w) != window_extent_.width || uint32_t(fb_h) != window_extent_.height) {
            auto surface = swapchain_->surface_extent();
            if (!surface) return surface.error();
            if (surface->width == 0 || surface->height == 0) {  // minimized after all
                glfwWaitEventsTimeout(0.1);
                continue;
            }
            HIMALAYA_TRY(rebuild_swapchain({uint32_t(fb_w), uint32_t(fb_h)}));
        }
        const double now = glfwGetTime();
        const double dt = now - last_time;
        last_time = now;
        handle_drops();
        handle_input(float(dt));
        if (imgui_) build_panel();

        const bool scripted_done =
            options_.frames && resized && (*options_.frames > 0 ? frames_ >= *options_.frames : renderer_->finished());
        if (scripted_done) {
            if (!options_.screenshot.empty()) HIMALAYA_TRY(save_screenshot(options_.screenshot));
            break;
        }
        if (screenshot_pending_) {
            screenshot_pending_ = false;
            const std::string path = options_.screenshot.empty() ? default_screenshot_name() : options_.screenshot;
            const Status st = save_screenshot(path);
            set_message(st ? "saved " + path : "screenshot failed: " + st.error().message, !st);
            continue;
        }
        HIMALAYA_TRY(render_frame());
        update_stats(now, dt);
        if (renderer_->finished() && !options_.frames) {
            // Nothing changes until the user acts: do not spin the CPU the denoiser may need.
            std::this_thread::sleep_for(
                std::chrono::milliseconds(options_.present_mode == VK_PRESENT_MODE_FIFO_KHR ? 0 : 4));
        } else if (renderer_->converged()) {
            std::this_thread::sleep_for(std::chrono::milliseconds(2));  // waiting for the final denoise
        }
    }
    HIMALAYA_TRY(ctx_.wait_idle());
    const renderer::RendererStats stats = renderer_->stats();
    if (options_.frames && !stats.denoise_error.empty() && renderer_->settings().denoise_enabled) {
        return make_error(ErrorCode::kInternal, "denoising failed: " + stats.denoise_error);
    }
    return {};
}

}  // namespace

Status run_viewer(const ViewerOptions& options, const CommonOptions& common) {
    const char* display = std::getenv("DISPLAY");
    const char* wayland = std::getenv("WAYLAND_DISPLAY");
    if ((!display || !*display) && (!wayland || !*wayland)) return no_display("DISPLAY and WAYLAND_DISPLAY are unset");
    auto scene = load_render_scene(options.scene, options.env);
    if (!scene) return scene.error();

    glfwSetErrorCallback(&on_glfw_error);
    if (!glfwInit()) return no_display("GLFW cannot open it: " + g_glfw_error);
    GlfwSession glfw_guard;
    if (!glfwVulkanSupported()) {
        return make_error(ErrorCode::kUnsupported,
                          "GLFW finds no Vulkan loader for windows; use `himalaya render` instead");
    }
    uint32_t count = 0;
    const char** names = glfwGetRequiredInstanceExtensions(&count);
    if (!names) return no_display("no Vulkan surface extension for this window system: " + g_glfw_error);

    rhi::ContextOptions ctx_options;
    ctx_options.device = common.device;
    ctx_options.validation = common.validation;
    ctx_options.require_swapchain = true;
    for (uint32_t i = 0; i < count; ++i) ctx_options.instance_extensions.emplace_back(names[i]);
    auto ctx = rhi::Context::create(ctx_options);
    if (!ctx) return ctx.error();

    Status result;
    {
        Viewer viewer(options, **ctx);
        result = viewer.init(std::move(*scene));
        if (result) result = viewer.run();
    }
    (*ctx)->collect();
    if (result && (*ctx)->validation_message_count() > 0) {
        return make_error(ErrorCode::kInternal, "validation layer reported " +
                                                    std::to_string((*ctx)->validation_message_count()) +
                                                    " message(s); last: " + (*ctx)->last_validation_message());
    }
    return result;
}

}  // namespace himalaya::app
