// himalaya denoise: offline denoising of EXR/PFM files (incl. Blender multilayer EXR) with any
// backend, optional comparison against a reference (PSNR/SSIM after the viewer's transform,
// relative MSE) and a pass/fail threshold for regression scripts.
#include "commands.h"

#include <himalaya/base/image_metrics.h>
#include <himalaya/denoise/backends.h>
#include <himalaya/denoise/gpu/gpu_unet_denoiser.h>
#include <himalaya/io/image_io.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>

namespace himalaya::app {

namespace {

struct DenoiseArgs {
    std::string input, color, albedo, normal;
    std::string denoiser = "atrous";
    std::string weights;
    std::string quality = "high";
    bool clean_aux = false;
    bool noisy_aux = false;
    std::string output;
    float ev = 0.0f;
    std::string ref;
    std::optional<double> max_error;  // --maxerror: finite, >= 0
    uint32_t threads = 0;
    std::string device = "auto";  // --denoise-device: auto, gpu (the Vulkan UNet, docs/gpu-unet.md) or cpu
};

// RGB float view of a 3- or 4-channel image.
denoise::HostImageView view_of(base::HostImage& img) {
    denoise::HostImageView v;
    v.data = img.pixels.data();
    v.format = img.channels == 4 ? denoise::PixelFormat::kFloat4 : denoise::PixelFormat::kFloat3;
    v.width = img.width;
    v.height = img.height;
    return v;
}

Result<base::HostImage> to_rgb(base::HostImage img, const std::string& what) {
    if (img.channels == 3) return img;
    if (img.channels == 4) {
        base::HostImage rgb(img.width, img.height, 3);
        for (size_t i = 0; i < img.pixel_count(); ++i) {
            for (int c = 0; c < 3; ++c) rgb.pixels[i * 3 + c] = img.pixels[i * 4 + c];
        }
        return rgb;
    }
    if (img.channels == 1) {
        base::HostImage rgb(img.width, img.height, 3);
        for (size_t i = 0; i < img.pixel_count(); ++i) {
            for (int c = 0; c < 3; ++c) rgb.pixels[i * 3 + c] = img.pixels[i];
        }
        return rgb;
    }
    return make_error(ErrorCode::kFormatError, what + " has " + std::to_string(img.channels) + " channels");
}

Status run_denoise(const DenoiseArgs& args, const CommonOptions& common) {
    if (args.device != "cpu" && args.device != "gpu" && args.device != "auto") {
        return make_error(ErrorCode::kInvalidArgument,
                          "--denoise-device must be auto, gpu or cpu, not '" + args.device + "'");
    }
    if (args.device == "gpu" && args.denoiser != "unet") {
        return make_error(ErrorCode::kInvalidArgument,
                          "--denoise-device gpu runs the unet denoiser only on files (GPU " + args.denoiser +
                              " runs inside the renderer: render --denoise-device gpu)");
    }
    if (args.input.empty() == args.color.empty()) {
        return make_error(ErrorCode::kInvalidArgument, "give either --input FILE.exr or --color FILE");
    }
    if (!args.input.empty() && (!args.albedo.empty() || !args.normal.empty())) {
        return make_error(ErrorCode::kInvalidArgument, "--albedo/--normal go with --color, not with --input");
    }
    if (!args.normal.empty() && args.albedo.empty() && args.input.empty()) {
        return make_error(ErrorCode::kInvalidArgument, "--normal needs --albedo (as in OIDN)");
    }
    if (args.clean_aux && args.noisy_aux)
        return make_error(ErrorCode::kInvalidArgument, "--clean-aux and --noisy-aux exclude each other");
    const std::string out_ext = extension_of(args.output);
    if (out_ext != "exr" && out_ext != "pfm" && out_ext != "png") {
        return make_error(ErrorCode::kInvalidArgument, "output '" + args.output + "': use .exr, .pfm or .png");
    }
    if (args.max_error && !(std::isfinite(*args.max_error) && *args.max_error >= 0.0)) {
        return make_error(ErrorCode::kInvalidArgument,
                          "--maxerror must be a finite relative MSE >= 0, not " + std::to_string(*args.max_error));
    }
    if (args.max_error && args.ref.empty()) return make_error(ErrorCode::kInvalidArgument, "--maxerror needs --ref");
    if (!std::isfinite(args.ev)) return make_error(ErrorCode::kInvalidArgument, "--ev must be finite");

    io::DenoiseInputs inputs;
    std::string color_name = args.input.empty() ? args.color : args.input;
    if (!args.input.empty()) {
        auto read = io::read_denoise_inputs(args.input);
        if (!read) return read.error();
        inputs = std::move(*read);
    } else {
        auto c = io::read_image(args.color);
        if (!c) return c.error();
        inputs.color = std::move(*c);
        if (!args.albedo.empty()) {
            auto a = io::read_image(args.albedo);
            if (!a) return a.error();
            inputs.albedo = std::move(*a);
        }
        if (!args.normal.empty()) {
            auto n = io::read_image(args.normal);
            if (!n) return n.error();
            inputs.normal = std::move(*n);
        }
    }
    auto color = to_rgb(std::move(inputs.color), color_name);
    if (!color) return color.error();
    base::HostImage albedo, normal;
    auto check_size = [&](const base::HostImage& img, const std::string& name) -> Status {
        if (img.width != color->width || img.height != color->height) {
            return make_error(ErrorCode::kInvalidArgument, name + " is " + std::to_string(img.width) + "x" +
                                                               std::to_string(img.height) + " but color is " +
                                                               std::to_string(color->width) + "x" +
                                                               std::to_string(color->height));
        }
        return {};
    };
    if (!inputs.albedo.empty()) {
        auto a = to_rgb(std::move(inputs.albedo), "albedo");
        if (!a) return a.error();
        albedo = std::move(*a);
        HIMALAYA_TRY(check_size(albedo, args.albedo.empty() ? "albedo" : args.albedo));
    }
    if (!inputs.normal.empty()) {
        auto n = to_rgb(std::move(inputs.normal), "normal");
        if (!n) return n.error();
        normal = std::move(*n);
        HIMALAYA_TRY(check_size(normal, args.normal.empty() ? "normal" : args.normal));
    }
    base::HostImage reference;
    if (!args.ref.empty()) {
        auto r = io::read_image(args.ref);
        if (!r) return r.error();
        auto rgb = to_rgb(std::move(*r), args.ref);
        if (!rgb) return rgb.error();
        reference = std::move(*rgb);
        HIMALAYA_TRY(check_size(reference, args.ref));
    }

    denoise::DenoiseBackendOptions options;
    options.name = args.denoiser;
    options.weights = args.weights;
    options.quality = args.quality;
    options.threads = args.threads;
    std::unique_ptr<rhi::Context> gpu;  // outlives the backend
    Result<std::unique_ptr<denoise::DenoiseBackend>> backend = make_error(ErrorCode::kInternal, "no backend");
    bool on_gpu = args.device == "gpu";
    if (args.device == "auto" && args.denoiser == "unet") {
        // The GPU when the device is one (not a CPU implementation such as lavapipe); no device: the CPU.
        auto ctx = make_context(common);
        if (ctx && (*ctx)->info().type != VK_PHYSICAL_DEVICE_TYPE_CPU) {
            gpu = std::move(*ctx);
            on_gpu = true;
        }
    }
    if (on_gpu) {
        if (!gpu) {
            auto ctx = make_context(common);
            if (!ctx) return ctx.error();
            gpu = std::move(*ctx);
        }
        backend = denoise::create_gpu_unet_backend(options, gpu.get());
    } else {
        backend = denoise::create_denoise_backend(options);
    }
    if (!backend) return backend.error();

    // Quality of the input, measured before the backend runs (a backend may sanitize in place).
    const float exposure = std::exp2(args.ev);
    base::ImageQuality in_quality;
    if (!reference.empty()) in_quality = base::measure_quality(*color, reference, exposure);

    base::HostImage output(color->width, color->height, 3);
    denoise::DenoiseRequest request;
    request.color = view_of(*color);
    if (!albedo.empty()) request.albedo = view_of(albedo);
    if (!normal.empty()) request.normal = view_of(normal);
    request.output = view_of(output);
    request.hdr = true;
    request.clean_aux = !args.noisy_aux;
    Progress progress("denoising", 100, "%");
    denoise::DenoiseControl control;
    control.progress = [&progress](float f) { progress.update(uint64_t(std::lround(f * 100.0f))); };
    const auto t0 = std::chrono::steady_clock::now();
    HIMALAYA_TRY((*backend)->denoise(request, control));
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    progress.finish();

    // The quality check comes before any output is written: a failed --maxerror leaves nothing.
    if (!reference.empty()) {
        const base::ImageQuality& in_q = in_quality;
        const base::ImageQuality out_q = base::measure_quality(output, reference, exposure);
        std::printf("input:    PSNR %.2f dB  SSIM %.4f  relMSE %.6f\n", in_q.psnr, in_q.ssim, in_q.relative_mse);
        std::printf("denoised: PSNR %.2f dB  SSIM %.4f  relMSE %.6f\n", out_q.psnr, out_q.ssim, out_q.relative_mse);
        if (args.max_error && !(out_q.relative_mse <= *args.max_error)) {
            return make_error(ErrorCode::kThresholdExceeded, "relative MSE " + std::to_string(out_q.relative_mse) +
                                                                 " exceeds --maxerror " +
                                                                 std::to_string(*args.max_error) + "; nothing written");
        }
    }
    if (out_ext == "png") {
        const base::HostImage display = base::display_transform(output, exposure);
        std::vector<uint8_t> rgba(display.pixel_count() * 4);
        for (size_t i = 0; i < display.pixel_count(); ++i) {
            for (int c = 0; c < 3; ++c) {
                rgba[i * 4 + c] =
                    uint8_t(std::lround(std::fmin(std::fmax(display.pixels[i * 3 + c], 0.0f), 1.0f) * 255.0f));
            }
            rgba[i * 4 + 3] = 255;
        }
        HIMALAYA_TRY(
            io::write_png_rgba8(args.output, output.width, output.height, rgba.data(), size_t(output.width) * 4));
    } else {
        HIMALAYA_TRY(io::write_image(args.output, output));
    }
    const std::string detail = (*backend)->detail();
    std::fprintf(stderr, "himalaya: denoised %s (%ux%u, %s%s%s) in %.3f s -> %s\n", color_name.c_str(), color->width,
                 color->height, std::string((*backend)->name()).c_str(), detail.empty() ? "" : (", " + detail).c_str(),
                 normal.empty() ? (albedo.empty() ? ", color only" : ", color+albedo") : ", color+albedo+normal",
                 seconds, args.output.c_str());
    return {};
}

}  // namespace

void add_denoise_command(CLI::App& app, CommonOptions& common, int* exit_code) {
    auto args = std::make_shared<DenoiseArgs>();
    auto* cmd = app.add_subcommand("denoise", "denoise EXR/PFM images (Blender multilayer EXR or separate files)");
    cmd->add_option("--input,-i", args->input,
                    "multilayer EXR (Combined / Denoising Albedo / Denoising Normal) or RGB EXR");
    cmd->add_option("--color,-c", args->color, "noisy color (.exr or .pfm)");
    cmd->add_option("--albedo,-a", args->albedo, "albedo (.exr or .pfm)");
    cmd->add_option("--normal,-n", args->normal, "normal (.exr or .pfm), needs --albedo");
    cmd->add_option("--denoiser", args->denoiser, "atrous, unet or oidn")->capture_default_str();
    cmd->add_option("--weights", args->weights, "UNet weights (.tza file or folder; default HIMALAYA_WEIGHTS)");
    cmd->add_option("--quality", args->quality, "fast, balanced or high")->capture_default_str();
    cmd->add_flag("--clean-aux", args->clean_aux, "albedo/normal are noise-free (default)");
    cmd->add_flag("--noisy-aux", args->noisy_aux, "albedo/normal are noisy");
    cmd->add_option("--output,-o", args->output, "output .exr, .pfm or .png (tonemapped)")->required();
    cmd->add_option("--ev", args->ev, "exposure in EV for .png output and metrics")->capture_default_str();
    cmd->add_option("--ref", args->ref, "reference image: print PSNR/SSIM/relative MSE");
    cmd->add_option("--maxerror", args->max_error, "fail when the relative MSE against --ref exceeds this");
    cmd->add_option("--threads", args->threads, "worker threads (0 = all)")->capture_default_str();
    cmd->add_option("--denoise-device", args->device,
                    "auto (gpu for unet when --device is a GPU, else cpu), gpu (unet in Vulkan compute on --device) "
                    "or cpu")
        ->capture_default_str();
    cmd->callback([args, &common, exit_code] {
        const Status st = run_denoise(*args, common);
        *exit_code = st ? 0 : report(st.error());
    });
}

}  // namespace himalaya::app
