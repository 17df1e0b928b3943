#include <himalaya/passes/ocio_display.h>

#include <OpenColorIO/OpenColorAppHelpers.h>
#include <OpenColorIO/OpenColorIO.h>

#include <algorithm>
#include <cstdlib>

namespace OCIO = OCIO_NAMESPACE;

namespace himalaya::passes {

namespace {

std::string join(const std::vector<std::string>& names) {
    std::string out;
    for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
    return out.empty() ? "none" : out;
}

struct Opened {
    OCIO::ConstConfigRcPtr config;
    std::string path, display, view, look;
};

Result<Opened> open(const OcioDisplaySettings& settings) {
    Opened o;
    o.path = settings.config;
    if (o.path.empty()) {
        const char* env = std::getenv("OCIO");
        if (!env || !*env) {
            return make_error(ErrorCode::kInvalidArgument,
                              "no OpenColorIO config: pass --ocio-config FILE or set $OCIO");
        }
        o.path = env;
    }
    try {
        o.config = OCIO::Config::CreateFromFile(o.path.c_str());
    } catch (const OCIO::Exception& e) {
        std::string what = e.what();
        for (char& c : what) c = c == '\n' ? ' ' : c;  // one line
        return make_error(ErrorCode::kInvalidArgument, "OpenColorIO config '" + o.path + "': " + what);
    }
    std::vector<std::string> displays;
    displays.reserve(size_t(std::max(0, o.config->getNumDisplays())));
    for (int i = 0; i < o.config->getNumDisplays(); ++i) displays.emplace_back(o.config->getDisplay(i));
    o.display = settings.display.empty() ? o.config->getDefaultDisplay() : settings.display;
    if (std::find(displays.begin(), displays.end(), o.display) == displays.end()) {
        return make_error(ErrorCode::kInvalidArgument,
                          "unknown OpenColorIO display '" + o.display + "' (valid: " + join(displays) + ")");
    }
    std::vector<std::string> views;
    views.reserve(size_t(std::max(0, o.config->getNumViews(o.display.c_str()))));
    for (int i = 0; i < o.config->getNumViews(o.display.c_str()); ++i) {
        views.emplace_back(o.config->getView(o.display.c_str(), i));
    }
    o.view = settings.view.empty() ? o.config->getDefaultView(o.display.c_str()) : settings.view;
    if (std::find(views.begin(), views.end(), o.view) == views.end()) {
        return make_error(ErrorCode::kInvalidArgument, "unknown OpenColorIO view '" + o.view + "' of display '" +
                                                           o.display + "' (valid: " + join(views) + ")");
    }
    if (!settings.look.empty()) {
        std::vector<std::string> looks;
        looks.reserve(size_t(std::max(0, o.config->getNumLooks())));
        for (int i = 0; i < o.config->getNumLooks(); ++i) looks.emplace_back(o.config->getLookNameByIndex(i));
        if (std::find(looks.begin(), looks.end(), settings.look) == looks.end()) {
            return make_error(ErrorCode::kInvalidArgument,
                              "unknown OpenColorIO look '" + settings.look + "' (valid: " + join(looks) + ")");
        }
        o.look = settings.look;
    }
    return o;
}

Result<OCIO::ConstCPUProcessorRcPtr> cpu_processor(const Opened& o) {
    try {
        auto transform = OCIO::DisplayViewTransform::Create();
        transform->setSrc(OCIO::ROLE_SCENE_LINEAR);
        transform->setDisplay(o.display.c_str());
        transform->setView(o.view.c_str());
        auto pipeline = OCIO::LegacyViewingPipeline::Create();
        pipeline->setDisplayViewTransform(transform);
        if (!o.look.empty()) {
            pipeline->setLooksOverrideEnabled(true);
            pipeline->setLooksOverride(o.look.c_str());
        }
        OCIO::ConstProcessorRcPtr processor = pipeline->getProcessor(o.config);
        return processor->getDefaultCPUProcessor();
    } catch (const OCIO::Exception& e) {
        std::string what = e.what();
        for (char& c : what) c = c == '\n' ? ' ' : c;
        return make_error(ErrorCode::kInvalidArgument, "OpenColorIO '" + o.display + "' / '" + o.view + "': " + what);
    }
}

}  // namespace

Status check_ocio_display(const OcioDisplaySettings& settings) {
    auto o = open(settings);
    if (!o) return o.error();
    return {};
}

Result<DisplayLut> bake_ocio_display(const OcioDisplaySettings& settings) {
    if (settings.lut_size < 2 || settings.lut_size > 128) {
        return make_error(ErrorCode::kInvalidArgument,
                          "the OpenColorIO LUT size must lie in 2..128, not " + std::to_string(settings.lut_size));
    }
    auto o = open(settings);
    if (!o) return o.error();
    auto cpu = cpu_processor(*o);
    if (!cpu) return cpu.error();
    DisplayLut lut;
    lut.size = settings.lut_size;
    const uint32_t n = lut.size;
    std::vector<double> axis(n);
    for (uint32_t i = 0; i < n; ++i) {
        // t = 0 stands for black (the shader maps 0 there), the rest for the shaper's values.
        axis[i] = i == 0 ? 0.0 : display_lut_unshaper(lut, double(i) / double(n - 1));
    }
    lut.rgb.resize(size_t(n) * n * n * 3);
    try {
        for (uint32_t b = 0; b < n; ++b) {
            for (uint32_t g = 0; g < n; ++g) {
                for (uint32_t r = 0; r < n; ++r) {
                    float* p = &lut.rgb[((size_t(b) * n + g) * n + r) * 3];
                    p[0] = float(axis[r]);
                    p[1] = float(axis[g]);
                    p[2] = float(axis[b]);
                    (*cpu)->applyRGB(p);
                }
            }
        }
    } catch (const OCIO::Exception& e) {
        return make_error(ErrorCode::kInternal, std::string("OpenColorIO processing failed: ") + e.what());
    }
    lut.description =
        "OpenColorIO " + o->path + ": " + o->display + " / " + o->view + (o->look.empty() ? "" : " + " + o->look);
    return lut;
}

Result<std::vector<float>> apply_ocio_display_cpu(const OcioDisplaySettings& settings, std::span<const float> rgb) {
    auto o = open(settings);
    if (!o) return o.error();
    auto cpu = cpu_processor(*o);
    if (!cpu) return cpu.error();
    std::vector<float> out(rgb.begin(), rgb.end());
    try {
        for (size_t i = 0; i + 2 < out.size(); i += 3) (*cpu)->applyRGB(&out[i]);
    } catch (const OCIO::Exception& e) {
        return make_error(ErrorCode::kInternal, std::string("OpenColorIO processing failed: ") + e.what());
    }
    return out;
}

}  // namespace himalaya::passes
