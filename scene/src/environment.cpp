#include <himalaya/io/image_io.h>
#include <himalaya/scene/scene.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <string>

namespace himalaya::scene {

Result<std::shared_ptr<const EnvironmentMap>> load_environment_map(const std::string& path, size_t* negative_clamped) {
    auto image = io::read_image(path);
    if (!image) return image.error();
    const auto fail = [&](const std::string& what) {
        return make_error(ErrorCode::kFormatError, "environment map '" + path + "': " + what);
    };
    if (image->channels < 3) {
        return fail("it has " + std::to_string(image->channels) + " channel(s); a lat-long map needs RGB");
    }
    const int64_t twice_height = int64_t(image->height) * 2;
    if (std::llabs(int64_t(image->width) - twice_height) > 1 || image->height > 32768) {
        return fail("it is " + std::to_string(image->width) + "x" + std::to_string(image->height) +
                    "; a latitude-longitude map is twice as wide as high (at most 65536x32768)");
    }
    auto map = std::make_shared<EnvironmentMap>();
    map->name = path;
    map->width = image->width;
    map->height = image->height;
    map->rgb.resize(size_t(map->width) * map->height * 3);
    size_t negative = 0;
    for (size_t p = 0; p < size_t(map->width) * map->height; ++p) {
        for (size_t c = 0; c < 3; ++c) {
            const float v = image->pixels[p * image->channels + c];
            if (!std::isfinite(v)) {
                return fail("texel (" + std::to_string(p % map->width) + ", " + std::to_string(p / map->width) +
                            ") is " + (std::isnan(v) ? "NaN" : "infinite") + "; radiance must be finite");
            }
            negative += v < 0.0f ? 1 : 0;
            map->rgb[p * 3 + c] = std::max(v, 0.0f);
        }
    }
    if (negative_clamped != nullptr) {
        *negative_clamped = negative;
    } else if (negative > 0) {  // lossy EXR compression leaves small negative values around bright texels
        spdlog::warn("environment map '{}': {} negative value(s) clamped to 0", path, negative);
    }
    return std::shared_ptr<const EnvironmentMap>(std::move(map));
}

glm::vec3 Environment::mean_radiance() const {
    if (!map || map->width == 0 || map->height == 0) return radiance;
    double sum[3] = {0.0, 0.0, 0.0};
    double weight = 0.0;
    for (uint32_t y = 0; y < map->height; ++y) {
        const double w = std::sin(3.14159265358979323846 * (double(y) + 0.5) / double(map->height));
        const float* row = map->rgb.data() + size_t(y) * map->width * 3;
        for (uint32_t x = 0; x < map->width; ++x) {
            for (int c = 0; c < 3; ++c) sum[c] += w * double(row[size_t(x) * 3 + c]);
        }
        weight += w * double(map->width);
    }
    return glm::vec3(float(sum[0] / weight), float(sum[1] / weight), float(sum[2] / weight)) * intensity;
}

glm::vec2 TextureTransform::apply(glm::vec2 uv) const {
    const float c = std::cos(rotation);
    const float s = std::sin(rotation);
    const glm::vec2 scaled = uv * scale;
    // glTF's rotation matrix [c s; -s c] (column-major mat3 in the extension's reference code).
    return offset + glm::vec2(c * scaled.x + s * scaled.y, -s * scaled.x + c * scaled.y);
}

}  // namespace himalaya::scene
