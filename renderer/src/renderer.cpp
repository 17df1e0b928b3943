#include <himalaya/renderer/renderer.h>

#include <spdlog/spdlog.h>

#include <himalaya/denoise/backends.h>
#include <himalaya/denoise/gpu/gpu_unet_stage.h>

#include <himalaya/graph/gpu_transfer.h>

#include <algorithm>
#include <glm/gtc/matrix_inverse.hpp>
#include <thread>

namespace himalaya::renderer {

namespace {

graph::ImportedImage imported(const rhi::Image& image, VkImageAspectFlags aspect = VK_IMAGE_ASPECT_COLOR_BIT) {
    return {image.handle(), image.view(), image.format(), image.extent(), aspect, image.usage()};
}

bool path_tracing_changed(const RenderSettings& a, const RenderSettings& b) {
    const auto& x = a.path_tracing;
    const auto& y = b.path_tracing;
    return x.max_bounces != y.max_bounces || x.next_event_estimation != y.next_event_estimation ||
           x.firefly_clamp != y.firefly_clamp || x.seed != y.seed;
}

bool same_camera(const scene::Camera& a, const scene::Camera& b) {
    return a.position == b.position && a.target == b.target && a.up == b.up &&
           a.vertical_fov_degrees == b.vertical_fov_degrees;
}

}  // namespace

const char* display_source_name(DisplaySource source) {
    switch (source) {
        case DisplaySource::kRaster:
            return "raster HDR";
        case DisplaySource::kAccumulation:
            return "accumulation";
        case DisplaySource::kDenoised:
            return "denoised";
    }
    return "?";
}

Result<std::unique_ptr<Renderer>> Renderer::create(rhi::Context& ctx, scene::Scene scene, VkFormat target_format,
                                                   VkExtent2D extent, const RenderSettings& settings,
                                                   passes::TonemapPath tonemap_path) {
    if (extent.width == 0 || extent.height == 0) {
        return make_error(ErrorCode::kInvalidArgument, "render size " + std::to_string(extent.width) + "x" +
                                                           std::to_string(extent.height) + " is empty");
    }
    std::unique_ptr<Renderer> r(new Renderer());
    r->ctx_ = &ctx;
    r->scene_ = std::move(scene);
    r->camera_ = r->scene_.camera;
    r->settings_ = settings;
    r->settings_.tonemap.auto_exposure.compensation_ev = settings.ev;
    r->settings_.auto_denoise_interval = std::max(1u, settings.auto_denoise_interval);
    r->extent_ = extent;
    auto resources = graph::FrameResources::create(ctx);
    if (!resources) return resources.error();
    r->resources_ = std::move(*resources);
    auto tonemap = passes::TonemappingPass::create(ctx, *r->resources_, target_format, tonemap_path, settings.tonemap);
    if (!tonemap) return tonemap.error();
    r->tonemap_ = std::move(*tonemap);
    return r;
}

Renderer::~Renderer() {
    if (denoiser_) denoiser_->destroy();
    if (ctx_) (void)ctx_->wait_idle();
}

Status Renderer::ensure_pt_images() {
    if (!reference_) {
        auto pass = passes::PathTracerPass::create(*ctx_, *resources_, scene_);
        if (!pass) return pass.error();
        reference_ = std::move(*pass);
    }
    if (!denoiser_ && settings_.denoise_enabled) {
        denoise::DenoiserOptions options;
        options.backend = settings_.denoiser;
        options.backend_factory = denoise::create_denoise_backend;
        options.gpu_stage_factory = denoise::create_gpu_denoise_stage;
        options.readback_timeout_s = settings_.denoise_readback_timeout_s;
        options.faults = settings_.denoiser_faults;
        if (options.backend.threads == 0) {
            // Leave one hardware thread to the render thread: the worker must never slow frames.
            options.backend.threads = std::max(1u, std::thread::hardware_concurrency() - 1);
        }
        auto denoiser = denoise::Denoiser::create(*ctx_, options);
        if (!denoiser) return denoiser.error();
        denoiser_ = std::move(*denoiser);
    }
    if (accumulation_.valid() && accumulation_.extent().width == extent_.width &&
        accumulation_.extent().height == extent_.height) {
        return {};
    }
    const VkImageUsageFlags storage =
        VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
    auto acc = rhi::Image::create(
        *ctx_, {extent_.width, extent_.height, VK_FORMAT_R32G32B32A32_SFLOAT, storage, "PT accumulation"});
    if (!acc) return acc.error();
    auto alb =
        rhi::Image::create(*ctx_, {extent_.width, extent_.height, VK_FORMAT_R16G16B16A16_SFLOAT, storage, "PT albedo"});
    if (!alb) return alb.error();
    auto nrm =
        rhi::Image::create(*ctx_, {extent_.width, extent_.height, VK_FORMAT_R16G16B16A16_SFLOAT, storage, "PT normal"});
    if (!nrm) return nrm.error();
    auto den = rhi::Image::create(
        *ctx_,
        {extent_.width, extent_.height, VK_FORMAT_R16G16B16A16_SFLOAT,
         VK_IMAGE_USAGE_TRANSFER_DST_BIT | VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT, "denoised"});
    if (!den) return den.error();
    accumulation_ = std::move(*acc);
    albedo_ = std::move(*alb);
    normal_ = std::move(*nrm);
    denoised_ = std::move(*den);
    accumulation_state_ = albedo_state_ = normal_state_ = denoised_state_ = graph::ResourceState{};
    denoised_generation_ = UINT32_MAX;
    reset_pending_ = true;
    return {};
}

Status Renderer::ensure_raster_images() {
    if (!forward_) {
        auto pass = passes::ForwardPass::create(*ctx_, *resources_, scene_);
        if (!pass) return pass.error();
        forward_ = std::move(*pass);
    }
    if (hdr_color_.valid() && hdr_color_.extent().width == extent_.width &&
        hdr_color_.extent().height == extent_.height) {
        return {};
    }
    auto hdr = rhi::Image::create(
        *ctx_, {extent_.width, extent_.height, VK_FORMAT_R16G16B16A16_SFLOAT,
                VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                "raster HDR"});
    if (!hdr) return hdr.error();
    auto depth = rhi::Image::create(*ctx_, {extent_.width, extent_.height, VK_FORMAT_D32_SFLOAT,
                                            VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT, "raster depth"});
    if (!depth) return depth.error();
    hdr_color_ = std::move(*hdr);
    depth_ = std::move(*depth);
    hdr_state_ = depth_state_ = graph::ResourceState{};
    return {};
}

graph::GlobalUniforms Renderer::make_globals() const {
    graph::GlobalUniforms g = passes::make_scene_uniforms(scene_, extent_, graph::exposure_from_ev(settings_.ev));
    const float aspect = float(extent_.width) / float(extent_.height);
    g.view = camera_.view_matrix();
    g.projection = camera_.projection_matrix(aspect);
    g.view_projection = g.projection * g.view;
    g.inverse_view_projection = glm::inverse(g.view_projection);
    g.camera_position_and_exposure = glm::vec4(camera_.position, graph::exposure_from_ev(settings_.ev));
    g.debug_render_mode = settings_.debug_render_mode;
    g.sample_index = sample_count_;
    return g;
}

void Renderer::reset_accumulation() {
    reset_pending_ = true;
}

void Renderer::set_settings(const RenderSettings& settings) {
    RenderSettings next = settings;
    next.tonemap.auto_exposure.compensation_ev = next.ev;
    next.auto_denoise_interval = std::max(1u, next.auto_denoise_interval);
    if (path_tracing_changed(settings_, next)) reset_pending_ = true;
    if (next.target_samples != 0 && sample_count_ > next.target_samples) reset_pending_ = true;
    if (!next.denoise_enabled && denoiser_) denoiser_->release_memory();  // cancels work in flight, frees memory
    const auto& a = settings_.denoiser;
    const auto& b = next.denoiser;
    if (denoiser_ && (a.name != b.name || a.weights != b.weights || a.quality != b.quality || a.device != b.device)) {
        denoiser_->set_backend(b);
        denoised_generation_ = UINT32_MAX;  // the shown result came from the old backend
    }
    if (denoiser_ && next.denoiser_faults != settings_.denoiser_faults) denoiser_->set_faults(next.denoiser_faults);
    if (next.tonemap != settings_.tonemap) {
        // Display only: never resets accumulation. A failure keeps the previous display transform.
        const Status st = tonemap_->set_settings(next.tonemap);
        if (!st) {
            spdlog::warn("tone mapping settings not applied: {}", st.error().message);
            next.tonemap = tonemap_->settings();
        }
    }
    settings_ = next;
}

void Renderer::set_camera(const scene::Camera& camera) {
    if (same_camera(camera, camera_)) return;
    camera_ = camera;
    reset_pending_ = true;
}

Status Renderer::resize(VkExtent2D extent) {
    if (extent.width == 0 || extent.height == 0) return {};                           // minimized: keep everything
    if (extent.width == extent_.width && extent.height == extent_.height) return {};  // e.g. present-mode change
    extent_ = extent;
    if (denoiser_) denoiser_->on_resize(extent.width, extent.height);
    reset_pending_ = true;
    if (accumulation_.valid()) HIMALAYA_TRY(ensure_pt_images());
    if (hdr_color_.valid()) HIMALAYA_TRY(ensure_raster_images());
    return {};
}

Status Renderer::set_scene(scene::Scene scene) {
    if (denoiser_) denoiser_->abort();
    HIMALAYA_TRY(ctx_->wait_idle());
    if (reference_) HIMALAYA_TRY(reference_->set_scene(scene));
    if (forward_) HIMALAYA_TRY(forward_->set_scene(scene));
    scene_ = std::move(scene);
    camera_ = scene_.camera;
    reset_pending_ = true;
    tonemap_->reset_auto_exposure();  // a new scene adapts at once
    return {};
}

bool Renderer::converged() const {
    return settings_.target_samples != 0 && sample_count_ >= settings_.target_samples && !reset_pending_;
}

bool Renderer::finished() const {
    if (settings_.mode == RenderMode::kRaster) return true;
    if (!converged()) return false;
    if (!settings_.denoise_enabled || !denoiser_) return true;
    if (denoiser_->error_count() > 0 && denoiser_->state() == denoise::DenoiseState::kIdle &&
        !denoiser_->last_error().empty()) {
        return true;  // failed: the raw accumulation is final
    }
    return denoised_generation_ == generation_ && denoised_samples_ == sample_count_ && !upload_recorded_;
}

Result<FrameSubmitInfo> Renderer::record(graph::RenderGraph& graph, uint32_t slot,
                                         std::optional<graph::ImageId> target) {
    FrameSubmitInfo submit;
    graph::FrameContext frame;
    resources_->fill(frame, slot);
    resources_->update_globals(slot, make_globals());
    upload_recorded_ = false;

    if (settings_.mode == RenderMode::kRaster) {
        HIMALAYA_TRY(ensure_raster_images());
        frame.hdr_color = graph.import_image("hdr_color", imported(hdr_color_), hdr_state_, {false, std::nullopt});
        const graph::ImageId depth = graph.import_image("depth", imported(depth_, VK_IMAGE_ASPECT_DEPTH_BIT),
                                                        depth_state_, {false, std::nullopt});
        forward_->record(graph, frame, frame.hdr_color, depth);
        last_source_ = DisplaySource::kRaster;
    } else {
        HIMALAYA_TRY(ensure_pt_images());
        if (reset_pending_) {
            ++generation_;
            sample_count_ = 0;
            last_trigger_samples_ = 0;
            manual_denoise_ = false;
            reset_pending_ = false;
            if (denoiser_) denoiser_->cancel_stale(generation_);
        }
        const graph::ImageId acc = graph.import_image("accumulation", imported(accumulation_), accumulation_state_);
        const graph::ImageId alb = graph.import_image("albedo", imported(albedo_), albedo_state_);
        const graph::ImageId nrm = graph.import_image("normal", imported(normal_), normal_state_);
        graph::ImageId den;

        // 1. Upload a finished result of this generation (the upload precedes this frame's trace).
        bool uploading = false;
        if (denoiser_ && settings_.denoise_enabled) {
            if (denoiser_->poll_upload_ready(generation_)) {  // the Denoiser logs worker errors once
                den = graph.import_image("denoised", imported(denoised_), denoised_state_, {false, std::nullopt});
                // A refused upload was reported and dropped by the Denoiser (last_error()).
                if (denoiser_->record_upload(graph, den)) {
                    uploading = true;
                    upload_recorded_ = true;
                    upload_samples_ = denoiser_->requested_sample_count();
                }
            }
        }

        // 2. Trace one more sample unless converged.
        const bool trace = settings_.target_samples == 0 || sample_count_ < settings_.target_samples;
        if (trace) {
            reference_->record(graph, frame, {acc, alb, nrm}, camera_, sample_count_, settings_.path_tracing);
            ++sample_count_;
        }

        // 3. Trigger: auto every `interval` samples, once more when accumulation reaches its target,
        //    and manual requests (also with auto on). The count recorded is the one read back.
        if (denoiser_ && settings_.denoise_enabled && !uploading && sample_count_ > 0 &&
            denoiser_->state() == denoise::DenoiseState::kIdle) {
            const bool final_missing = converged() &&
                                       (denoised_generation_ != generation_ || denoised_samples_ != sample_count_) &&
                                       last_trigger_samples_ != sample_count_;
            const bool interval_due = sample_count_ - last_trigger_samples_ >= settings_.auto_denoise_interval;
            const bool want = manual_denoise_ || (settings_.auto_denoise && (interval_due || final_missing));
            if (want) {
                auto accepted = denoiser_->request_denoise(generation_, sample_count_, extent_.width, extent_.height);
                if (!accepted) return accepted.error();
                if (*accepted) {
                    if (denoiser_->record_readback(graph, acc, alb, nrm)) {
                        if (auto signal = denoiser_->launch_processing())
                            submit.signals.push_back(signal->submit_info());
                    }
                    last_trigger_samples_ = sample_count_;
                    manual_denoise_ = false;
                }
            }
        }

        // 4. Tonemapping source: the denoised image when wanted and current (or uploaded this frame).
        const bool use_denoised =
            settings_.show_denoised && settings_.denoise_enabled && (uploading || denoised_generation_ == generation_);
        if (use_denoised) {
            if (!den.valid()) den = graph.import_image("denoised", imported(denoised_), denoised_state_);
            frame.hdr_color = den;
            last_source_ = DisplaySource::kDenoised;
        } else {
            frame.hdr_color = acc;
            last_source_ = DisplaySource::kAccumulation;
        }
    }
    if (target) {
        frame.target = *target;
        tonemap_->record(graph, frame);
    }
    return submit;
}

void Renderer::after_submit() {
    if (upload_recorded_ && denoiser_ && denoiser_->complete_upload()) {
        ++uploads_shown_;
        denoised_generation_ = generation_;
        denoised_samples_ = upload_samples_;
        upload_recorded_ = false;
    }
}

RendererStats Renderer::stats() const {
    RendererStats s;
    s.sample_count = sample_count_;
    s.generation = generation_;
    s.converged = converged();
    s.source = last_source_;
    s.last_trigger_sample_count = last_trigger_samples_;
    s.uploads_shown = uploads_shown_;
    s.denoised_sample_count = denoised_generation_ == generation_ ? denoised_samples_ : 0;
    if (denoiser_) {
        s.denoise_state = denoiser_->state();
        s.denoise_timings = denoiser_->last_timings();
        s.denoise_error = denoiser_->last_error();
        s.denoise_memory_bytes = denoiser_->memory_bytes();
        s.denoise_device = std::string(denoiser_->device());
    }
    return s;
}

Result<base::HostImage> Renderer::read(const rhi::Image& image, graph::ResourceState& state) {
    auto bytes = graph::download_texels(*ctx_, imported(image), state);
    if (!bytes) return bytes.error();
    return graph::unpack_texels(bytes->data(), image.extent().width, image.extent().height, image.format());
}

Result<base::HostImage> Renderer::read_display_hdr() {
    HIMALAYA_TRY(ctx_->wait_idle());
    switch (last_source_) {
        case DisplaySource::kRaster:
            return read(hdr_color_, hdr_state_);
        case DisplaySource::kDenoised:
            return read(denoised_, denoised_state_);
        case DisplaySource::kAccumulation:
            break;
    }
    return read(accumulation_, accumulation_state_);
}

Result<base::HostImage> Renderer::read_aov(Aov aov) {
    if (!accumulation_.valid()) return make_error(ErrorCode::kInvalidArgument, "AOVs exist only in path-tracing mode");
    HIMALAYA_TRY(ctx_->wait_idle());
    switch (aov) {
        case Aov::kColor:
            return read(accumulation_, accumulation_state_);
        case Aov::kAlbedo:
            return read(albedo_, albedo_state_);
        case Aov::kNormal:
            return read(normal_, normal_state_);
    }
    return make_error(ErrorCode::kInternal, "unknown AOV");
}

}  // namespace himalaya::renderer
