#include <himalaya/denoise/unet/unet_weights.h>

#include <cstdlib>

namespace himalaya::denoise {

UnetFeatures UnetFeatures::of(const DenoiseRequest& request) {
    UnetFeatures f;
    f.hdr = request.hdr;
    f.albedo = request.albedo.data != nullptr;
    f.normal = request.normal.data != nullptr;
    f.clean_aux = request.clean_aux;
    return f;
}

std::string UnetFeatures::describe() const {
    std::string s = hdr ? "hdr color" : "ldr color";
    if (albedo) s += " + albedo";
    if (normal) s += " + normal";
    if (albedo && normal) s += clean_aux ? " (clean aux)" : " (noisy aux)";
    return s;
}

Result<std::vector<std::string>> unet_weight_candidates(const UnetFeatures& features, DenoiseQuality quality) {
    if (features.normal && !features.albedo) {
        return make_error(ErrorCode::kInvalidArgument,
                          "unet: a normal image needs an albedo image too (no model takes color + normal)");
    }
    // cleanAux only matters when both albedo and normal are present.
    std::string slot = features.hdr ? "rt_hdr" : "rt_ldr";
    if (features.albedo && features.normal) {
        slot += features.clean_aux ? "_calb_cnrm" : "_alb_nrm";
    } else if (features.albedo) {
        slot += "_alb";
    }
    std::vector<std::string> names;
    const auto add_slot = [&](const std::string& base) {
        if (quality == DenoiseQuality::kHigh) names.push_back(base + "_large.tza");
        if (quality == DenoiseQuality::kFast) names.push_back(base + "_small.tza");
        names.push_back(base + ".tza");
    };
    add_slot(slot);
    // Clean aux without clean-aux weights: the noisy-aux network (trained on noisier aux than it
    // gets, so it does not hallucinate detail from them); Himalaya ships only noisy-aux weights.
    if (features.albedo && features.normal && features.clean_aux) {
        add_slot(std::string(features.hdr ? "rt_hdr" : "rt_ldr") + "_alb_nrm");
    }
    return names;
}

Result<std::filesystem::path> find_unet_weights(const std::filesystem::path& folder, const UnetFeatures& features,
                                                DenoiseQuality quality) {
    auto names = unet_weight_candidates(features, quality);
    if (!names) return names.error();
    std::string tried;
    for (const std::string& name : *names) {
        std::error_code ec;
        const std::filesystem::path path = folder / name;
        if (std::filesystem::is_regular_file(path, ec)) return path;
        tried += (tried.empty() ? "" : ", ") + name;
    }
    return make_error(ErrorCode::kNotFound, "unet: no weights for " + features.describe() + " in " + folder.string() +
                                                " (looked for " + tried + ")");
}

std::vector<std::filesystem::path> default_weight_locations() {
    std::vector<std::filesystem::path> places;
    if (const char* env = std::getenv("HIMALAYA_WEIGHTS"); env && *env) places.emplace_back(env);
    std::error_code ec;
    const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (!ec && exe.has_parent_path()) {
        places.push_back(exe.parent_path() / "weights");
        places.push_back((exe.parent_path() / ".." / "share" / "himalaya" / "weights").lexically_normal());
    }
#ifdef HIMALAYA_WEIGHTS_INSTALL_DIR
    places.emplace_back(HIMALAYA_WEIGHTS_INSTALL_DIR);
#endif
#ifdef HIMALAYA_WEIGHTS_SOURCE_DIR
    places.emplace_back(HIMALAYA_WEIGHTS_SOURCE_DIR);
#endif
    return places;
}

Result<std::filesystem::path> find_default_weights() {
    // A HIMALAYA_WEIGHTS that names nothing is a mistake to report, not a reason to fall back to
    // the shipped weights without a word.
    if (const char* env = std::getenv("HIMALAYA_WEIGHTS"); env && *env) {
        std::error_code ec;
        if (!std::filesystem::exists(env, ec))
            return make_error(ErrorCode::kNotFound, "unet: HIMALAYA_WEIGHTS is '" + std::string(env) +
                                                        "', which does not exist (a .tza file or a folder)");
    }
    std::string tried;
    for (const std::filesystem::path& place : default_weight_locations()) {
        std::error_code ec;
        if (std::filesystem::exists(place, ec)) return place;
        tried += (tried.empty() ? "" : ", ") + place.string();
    }
    return make_error(ErrorCode::kNotFound, "unet: no weights found (looked in " + tried +
                                                "); pass --weights FILE.tza or a folder, or set HIMALAYA_WEIGHTS");
}

Result<std::filesystem::path> resolve_unet_weights(const std::string& weights, const UnetFeatures& features,
                                                   DenoiseQuality quality) {
    std::filesystem::path place = weights;
    if (place.empty()) {
        auto found = find_default_weights();
        if (!found) return found.error();
        place = *found;
    }
    std::error_code ec;
    if (std::filesystem::is_directory(place, ec)) return find_unet_weights(place, features, quality);
    return place;
}

}  // namespace himalaya::denoise
