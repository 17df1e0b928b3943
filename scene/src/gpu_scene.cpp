#include <himalaya/scene/gpu_scene.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace himalaya::scene {

namespace {

glm::vec3 unit_or(const glm::vec3& v, const glm::vec3& fallback) {
    const float len = glm::length(v);
    return len > 0.0f && std::isfinite(len) ? v / len : fallback;
}

}  // namespace

Result<GpuScene> flatten_scene(const Scene& scene, const BvhBuildOptions& options) {
    HIMALAYA_TRY(scene.validate());
    const std::vector<TriangleRef> refs = scene.traced_triangles();
    if (refs.size() >= size_t(kGpuInvalidIndex) / 2) {
        return make_error(ErrorCode::kInvalidArgument,
                          "scene '" + scene.name + "' has too many triangles: " + std::to_string(refs.size()));
    }
    std::vector<Triangle> positions;
    positions.reserve(refs.size());
    for (const TriangleRef& ref : refs) positions.push_back(scene.triangle(ref));
    auto bvh = Bvh::build(positions, options);
    if (!bvh) return bvh.error();

    GpuScene gpu;
    gpu.nodes.reserve(bvh->nodes().size());
    for (const BvhNode& node : bvh->nodes()) {
        gpu.nodes.push_back(GpuBvhNode{node.bounds.min, node.first, node.bounds.max, node.count});
    }

    // Emitters, re-indexed to the BVH leaf order of the triangles.
    std::vector<uint32_t> gpu_index_of(refs.size(), kGpuInvalidIndex);
    for (uint32_t i = 0; i < bvh->triangle_order().size(); ++i) gpu_index_of[bvh->triangle_order()[i]] = i;
    std::vector<uint32_t> emitter_of(refs.size(), kGpuInvalidIndex);
    auto usable = [&](const EmissiveTriangle& e) {
        return e.triangle < refs.size() && e.power > 0.0f && std::isfinite(e.power) && e.mesh < scene.meshes.size();
    };
    double total_power = 0.0;
    std::vector<double> light_power(scene.meshes.size(), 0.0);
    for (const EmissiveTriangle& e : scene.emissive_triangles) {
        if (!usable(e)) continue;
        total_power += e.power;
        light_power[e.mesh] += e.power;
    }
    const auto lights = double(std::count_if(light_power.begin(), light_power.end(), [](double p) { return p > 0.0; }));
    if (total_power > 0.0) {
        double cumulative = 0.0;
        for (const EmissiveTriangle& e : scene.emissive_triangles) {
            if (!usable(e)) continue;
            const double pdf = (1.0 - kEmitterLightShare) * double(e.power) / total_power +
                               kEmitterLightShare * double(e.power) / (light_power[e.mesh] * lights);
            cumulative += pdf;
            emitter_of[e.triangle] = uint32_t(gpu.emissive.size());
            gpu.emissive.push_back(
                GpuEmissiveTriangle{gpu_index_of[e.triangle], e.area, float(pdf), float(std::min(cumulative, 1.0))});
        }
        gpu.emissive.back().cdf = 1.0f;
    }

    gpu.triangles.reserve(refs.size());
    gpu.attributes.reserve(refs.size());
    gpu.triangle_source = bvh->triangle_order();
    for (uint32_t source : bvh->triangle_order()) {
        const TriangleRef ref = refs[source];
        const Mesh& mesh = scene.meshes[ref.mesh];
        const uint32_t* index = &mesh.indices[size_t(ref.triangle) * 3];
        const Triangle t = scene.triangle(ref);
        const glm::vec3 e1 = t.v1 - t.v0;
        const glm::vec3 e2 = t.v2 - t.v0;
        gpu.triangles.push_back(GpuTriangle{t.v0, mesh.material, e1, emitter_of[source], e2,
                                            mesh.has_tangents ? kGpuTriangleHasTangents : 0u});
        const glm::vec3 geometric = unit_or(glm::cross(e1, e2), glm::vec3(0.0f, 1.0f, 0.0f));
        GpuTriangleAttributes a;
        for (int k = 0; k < 3; ++k) {
            const Vertex& v = mesh.vertices[index[k]];
            a.normal[k] = glm::vec4(unit_or(v.normal, geometric), 0.0f);
            if (mesh.has_tangents) {
                a.tangent[k] =
                    glm::vec4(unit_or(glm::vec3(v.tangent), glm::vec3(0.0f)), v.tangent.w < 0.0f ? -1.0f : 1.0f);
            }
            a.uv[k] = v.uv;
        }
        gpu.attributes.push_back(a);
    }

    for (const Material& m : scene.materials) {
        GpuMaterial g;
        g.base_color = m.base_color;
        g.metallic = m.metallic;
        g.emission = m.emission;
        g.roughness = m.roughness;
        g.base_color_texture = m.base_color_texture;
        g.metallic_roughness_texture = m.metallic_roughness_texture;
        g.normal_texture = m.normal_texture;
        g.emissive_texture = m.emissive_texture;
        g.normal_scale = m.normal_scale;
        g.specular = m.specular;
        g.transmission_texture = m.transmission_texture;
        g.flags = m.thin_walled ? kGpuMaterialThinWalled : 0u;
        g.transmission = std::clamp(m.transmission, 0.0f, 1.0f);
        const bool untextured = m.base_color_texture < 0 && m.metallic_roughness_texture < 0 && m.normal_texture < 0 &&
                                m.transmission_texture < 0 && m.emissive_texture < 0;
        if (m.thin_walled && g.transmission > 0.0f && m.metallic < 1.0f && m.roughness * m.roughness < kGpuDeltaAlpha &&
            untextured && !m.is_emissive()) {
            g.flags |= kGpuMaterialShadowTransparent;
            gpu.header.flags |= kGpuSceneHasShadowTransparent;
        }
        g.ior = std::max(m.ior, 1.0f);
        if (!m.thin_walled && m.attenuation_distance > 0.0f) {
            // transmittance attenuation_color at attenuation_distance: sigma = -ln(c) / d
            const glm::vec3 c = glm::clamp(m.attenuation_color, glm::vec3(1e-6f), glm::vec3(1.0f));
            g.absorption = -glm::log(c) / m.attenuation_distance;
        }
        for (size_t k = 0; k < kTextureSlotCount; ++k) {
            const TextureTransform& tt = m.texture_transforms[k];
            const float c = std::cos(tt.rotation);
            const float s = std::sin(tt.rotation);
            // uv' = offset + [c s; -s c] (scale ∘ uv): columns of the 2×2 part, then the offset.
            g.uv_transform[k][0] = glm::vec4(c * tt.scale.x, -s * tt.scale.x, s * tt.scale.y, c * tt.scale.y);
            g.uv_transform[k][1] = glm::vec4(tt.offset, 0.0f, 0.0f);
        }
        gpu.materials.push_back(g);
    }
    for (const Sphere& s : scene.spheres) {
        GpuSphere g;
        g.center = s.center;
        g.radius = s.radius;
        g.material = s.material;
        gpu.spheres.push_back(g);
    }

    GpuSceneHeader& h = gpu.header;
    h.node_count = uint32_t(gpu.nodes.size());
    h.triangle_count = uint32_t(gpu.triangles.size());
    h.material_count = uint32_t(gpu.materials.size());
    h.emissive_count = uint32_t(gpu.emissive.size());
    h.sphere_count = uint32_t(gpu.spheres.size());
    h.texture_count = uint32_t(scene.textures.size());
    h.bvh_depth = bvh->depth();
    Aabb bounds;
    for (const Triangle& t : positions) {
        bounds.extend(t.v0);
        bounds.extend(t.v1);
        bounds.extend(t.v2);
    }
    for (const Sphere& s : scene.spheres) {
        bounds.extend(s.center - glm::vec3(s.radius));
        bounds.extend(s.center + glm::vec3(s.radius));
    }
    if (!bounds.empty()) {
        h.bounds_min = bounds.min;
        h.bounds_max = bounds.max;
    }
    const glm::vec3 largest = glm::max(glm::abs(h.bounds_min), glm::abs(h.bounds_max));
    h.ray_epsilon = std::max(1e-6f, 1e-5f * std::max(largest.x, std::max(largest.y, largest.z)));
    h.emissive_power = float(total_power);
    h.environment_radiance = glm::vec4(scene.environment.radiance, 0.0f);
    if (const auto& map = scene.environment.map) {
        const EnvironmentDistribution dist = build_environment_distribution(*map);
        h.env_width = map->width;
        h.env_height = map->height;
        const float radians = glm::radians(scene.environment.rotation_degrees);
        h.env_rotation_cos = std::cos(radians);
        h.env_rotation_sin = std::sin(radians);
        h.env_intensity = scene.environment.intensity;
        h.env_flags = kGpuEnvHasMap | (dist.sampleable && scene.environment.intensity > 0.0f ? kGpuEnvSampleable : 0u);
        gpu.env_texels = map->rgb;
        gpu.env_conditional = dist.conditional;
        gpu.env_marginal = dist.marginal;
    }

    if (gpu.nodes.empty()) gpu.nodes.emplace_back();
    if (gpu.triangles.empty()) gpu.triangles.emplace_back();
    if (gpu.attributes.empty()) gpu.attributes.emplace_back();
    if (gpu.materials.empty()) gpu.materials.emplace_back();
    if (gpu.emissive.empty()) gpu.emissive.emplace_back();
    if (gpu.spheres.empty()) gpu.spheres.emplace_back();
    if (gpu.env_texels.empty()) gpu.env_texels.push_back(0.0f);
    if (gpu.env_conditional.empty()) gpu.env_conditional.emplace_back();
    if (gpu.env_marginal.empty()) gpu.env_marginal.emplace_back();
    return gpu;
}

}  // namespace himalaya::scene
