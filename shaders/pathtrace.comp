#version 460
// Path tracer: one sample per pixel per dispatch over the CPU-built BVH, with Lambertian + GGX
// (metal / dielectric specular) materials and smooth or rough (GGX) dielectric transmission,
// emissive geometry and the environment map sampled by next-event estimation with multiple
// importance sampling (power heuristic), Beer's-law absorption inside volumes, Russian roulette.
// Beauty, albedo and normal are accumulated together as running means, so the auxiliaries are as
// clean and anti-aliased as the beauty image (what OIDN's cleanAux expects).
#include "common/bindings.glsl"
#include "common/scene.glsl"
#define PBR_EXPLICIT_LOD
#include "common/pbr.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

layout(set = 4, binding = 0, rgba32f) uniform image2D accumulation;
layout(set = 4, binding = 1, rgba16f) uniform image2D aux_albedo;
layout(set = 4, binding = 2, rgba16f) uniform image2D aux_normal;

layout(push_constant) uniform PathTraceParams {
    vec4 camera_position;   // xyz
    vec4 camera_forward;    // xyz unit
    vec4 camera_right;      // xyz scaled by tan(fov/2) * aspect
    vec4 camera_up;         // xyz scaled by tan(fov/2)
    uint sample_index;      // samples already accumulated (0 = overwrite)
    uint seed;
    uint max_bounces;
    uint flags;             // FLAG_NEE, FLAG_LIGHT_ONLY
    float firefly_clamp;    // max sample luminance, 0 = off
    uint width;
    uint height;
    uint pad;
} pc;

#define FLAG_NEE 1u
#define FLAG_LIGHT_ONLY 2u  // tests: emitters and the map only through next-event estimation
#define DELTA_ALPHA 1e-3      // GGX alpha below which a dielectric is a delta surface (kGpuDeltaAlpha)

// --- random numbers: a PCG hash stream per (pixel, sample, seed), deterministic -------------------
uint pcg(uint v) {
    uint state = v * 747796405u + 2891336453u;
    uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}
uint rng_state;
float rnd() {
    rng_state = pcg(rng_state);
    return float(rng_state >> 8) * (1.0 / 16777216.0);
}

// --- materials (shared model: common/pbr.glsl) ----------------------------------------------------
// A material is the mixture  t_w × dielectric BTDF/BRDF  +  (1 - t_w) × opaque BRDF, with
// t_w = (1 - metallic) × transmission. Each vertex picks one component with its weight (the
// throughput is unchanged: the pick probability equals the mixture weight) and treats it as the
// whole BSDF — next-event estimation and MIS included, which the opaque component alone uses.
struct Bsdf {
    vec3 diffuse;     // Lambertian albedo
    vec3 f0;          // specular reflectance at normal incidence
    float f90;        // at grazing incidence: 1 for metals, the specular factor for dielectrics
    float alpha;      // GGX alpha
    vec3 emission;
    bool dielectric;  // the transmissive component was picked
    vec3 tint;        // its transmission colour (base colour)
    float ior;
    bool thin;
    vec3 absorption;  // Beer's law coefficient inside (closed volumes)
};

// uv of texture slot `slot` of material `m` (KHR_texture_transform).
vec2 material_uv(uint m, int slot, vec2 uv) {
    vec4 a = scene_materials[m].uv_transform[2 * slot];
    vec2 o = scene_materials[m].uv_transform[2 * slot + 1].xy;
    return a.xy * uv.x + a.zw * uv.y + o;
}

vec3 material_emission(uint m, vec2 uv) {
    vec3 emission = scene_materials[m].emission;
    int tex = scene_materials[m].emissive_texture;
    if (tex >= 0) emission *= srgb_to_linear(sample_texture(tex, material_uv(m, SCENE_SLOT_EMISSIVE, uv)).rgb);
    return emission;
}

Bsdf material_at(SceneSurface s, float pick) {
    uint mi = s.material;
    vec3 base = scene_materials[mi].base_color;
    float metallic = scene_materials[mi].metallic;
    float roughness = scene_materials[mi].roughness;
    float transmission = scene_materials[mi].transmission;
    int bct = scene_materials[mi].base_color_texture;
    if (bct >= 0) base *= srgb_to_linear(sample_texture(bct, material_uv(mi, SCENE_SLOT_BASE_COLOR, s.uv)).rgb);
    int mrt = scene_materials[mi].metallic_roughness_texture;
    if (mrt >= 0) {
        vec4 mr = sample_texture(mrt, material_uv(mi, SCENE_SLOT_METALLIC_ROUGHNESS, s.uv));
        metallic *= mr.b;
        roughness *= mr.g;
    }
    int tt = scene_materials[mi].transmission_texture;
    if (tt >= 0 && transmission > 0.0) {
        transmission *= sample_texture(tt, material_uv(mi, SCENE_SLOT_TRANSMISSION, s.uv)).r;
    }
    Bsdf b;
    b.emission = material_emission(mi, s.uv);
    float t_w = (1.0 - metallic) * transmission;
    b.dielectric = pick < t_w;
    b.tint = base;
    b.ior = scene_materials[mi].ior;
    b.thin = (scene_materials[mi].flags & SCENE_MATERIAL_THIN_WALLED) != 0u;
    b.absorption = scene_materials[mi].absorption;
    b.alpha = roughness * roughness;
    if (b.dielectric) {
        b.diffuse = vec3(0.0);
        b.f0 = vec3(0.0);
        b.f90 = 0.0;
        return b;
    }
    // The opaque component alone: metal weight m / (1 - t_w) of it.
    float m = t_w < 1.0 ? metallic / (1.0 - t_w) : metallic;
    b.diffuse = base * (1.0 - m);
    b.f0 = specular_f0(base, m, scene_materials[mi].specular);
    b.f90 = specular_f90(m, scene_materials[mi].specular);
    b.alpha = max(b.alpha, 2e-3);
    return b;
}

// GGX distribution of visible normals (Heitz 2018) in the frame where the normal is +z.
vec3 sample_ggx_vndf(vec3 v, float alpha, vec2 u) {
    vec3 vh = normalize(vec3(alpha * v.x, alpha * v.y, v.z));
    float lensq = vh.x * vh.x + vh.y * vh.y;
    vec3 t1 = lensq > 0.0 ? vec3(-vh.y, vh.x, 0.0) * inversesqrt(lensq) : vec3(1.0, 0.0, 0.0);
    vec3 t2 = cross(vh, t1);
    float r = sqrt(u.x);
    float phi = 2.0 * kPi * u.y;
    float p1 = r * cos(phi);
    float p2 = r * sin(phi);
    float s = 0.5 * (1.0 + vh.z);
    p2 = (1.0 - s) * sqrt(max(0.0, 1.0 - p1 * p1)) + s * p2;
    vec3 nh = p1 * t1 + p2 * t2 + sqrt(max(0.0, 1.0 - p1 * p1 - p2 * p2)) * vh;
    return normalize(vec3(alpha * nh.x, alpha * nh.y, max(0.0, nh.z)));
}

float specular_weight(Bsdf b, float n_v) {
    float spec = dot(fresnel_schlick(b.f0, b.f90, n_v), vec3(1.0 / 3.0));
    float diff = dot(b.diffuse, vec3(1.0 / 3.0)) * (1.0 - spec);
    if (spec <= 1e-6) return 0.0;  // pure Lambertian: cosine sampling alone, zero-variance furnace
    if (diff <= 1e-6) return 1.0;  // pure specular (metal)
    return clamp(spec / (spec + diff), 0.05, 0.95);
}

// BSDF value (times cos) and pdf of the combined lobe sampler for directions v (to viewer) and l.
vec3 eval_bsdf(Bsdf b, vec3 n, vec3 v, vec3 l, out float pdf) {
    float n_l = dot(n, l);
    float n_v = dot(n, v);
    pdf = 0.0;
    if (n_l <= 0.0 || n_v <= 0.0) return vec3(0.0);
    vec3 h = normalize(v + l);
    float n_h = max(dot(n, h), 0.0);
    float v_h = max(dot(v, h), 0.0);
    vec3 F = fresnel_schlick(b.f0, b.f90, v_h);
    float D = ggx_d(n_h, b.alpha);
    float G = smith_g1(n_v, b.alpha) * smith_g1(n_l, b.alpha);
    vec3 spec = F * D * G / (4.0 * n_v * n_l);
    vec3 diff = b.diffuse * (vec3(1.0) - F) / kPi;
    float ps = specular_weight(b, n_v);
    pdf = ps * D * n_h / (4.0 * v_h + 1e-8) + (1.0 - ps) * n_l / kPi;
    return (spec + diff) * n_l;
}

void basis(vec3 n, out vec3 t, out vec3 bt) {
    float s = n.z >= 0.0 ? 1.0 : -1.0;
    float a = -1.0 / (s + n.z);
    float c = n.x * n.y * a;
    t = vec3(1.0 + s * n.x * n.x * a, s * c, -s * n.x);
    bt = vec3(c, s + n.y * n.y * a, -n.y);
}

vec3 sample_bsdf(Bsdf b, vec3 n, vec3 v) {
    vec3 t, bt;
    basis(n, t, bt);
    float u1 = rnd(), u2 = rnd();
    if (rnd() < specular_weight(b, dot(n, v))) {
        float a2 = b.alpha * b.alpha;
        float cos_t = sqrt((1.0 - u1) / (1.0 + (a2 - 1.0) * u1));
        float sin_t = sqrt(max(1.0 - cos_t * cos_t, 0.0));
        float phi = 2.0 * kPi * u2;
        vec3 h = normalize(t * (sin_t * cos(phi)) + bt * (sin_t * sin(phi)) + n * cos_t);
        return reflect(-v, h);
    }
    float r = sqrt(u1);
    float phi = 2.0 * kPi * u2;
    return normalize(t * (r * cos(phi)) + bt * (r * sin(phi)) + n * sqrt(max(1.0 - u1, 0.0)));
}

float power_heuristic(float a, float b) {
    float a2 = a * a;
    return a2 / max(a2 + b * b, 1e-30);
}

// Solid-angle pdf with which next-event estimation picks the point `p` on emitter `e`.
float light_pdf(uint e, vec3 origin, vec3 p, vec3 light_normal) {
    vec3 d = p - origin;
    float dist2 = dot(d, d);
    float cos_l = abs(dot(light_normal, normalize(d)));
    SceneEmissiveTriangle em = scene_emissive[e];
    return em.pdf / em.area * dist2 / max(cos_l, 1e-8);
}

// Samples the dielectric component at a surface with shading normal `n` (facing `v`), geometric
// normal `face_ng` (facing `v`), `entering` (the ray arrives from outside). Returns the new
// direction (0 = absorbed) and multiplies `weight` by f cos / pdf; `medium` becomes the absorption
// of the volume the new direction travels in.
// Rough surfaces sample a GGX visible normal m (Heitz 2018), then reflect or refract about m with
// probability F(v.m). Each event weighs 1 (× tint when transmitted): the masking term G1(l) of
// single-scattering GGX is left out and a direction that would leave on the wrong side is
// mirrored back through the surface, so no energy is lost — what single scattering loses at high
// roughness is returned as if scattered again between microfacets (energy-conserving, as the
// white furnace checks).
vec3 sample_dielectric(Bsdf b, vec3 n, vec3 face_ng, vec3 v, bool entering, inout vec3 weight, inout vec3 medium,
                       out bool passed_through) {
    passed_through = false;
    if (dot(v, n) <= 1e-6) n = face_ng;
    bool smooth_surface = b.alpha < DELTA_ALPHA;
    if (smooth_surface && b.thin) {
        // A smooth thin shell: Fresnel at the geometric normal (the shell's two faces are
        // parallel), reflection about the shading normal, transmission straight on — the
        // expectation scene_surface_transmittance gives shadow rays.
        if (rnd() < fresnel_dielectric(max(dot(v, face_ng), 1e-6), b.ior)) {
            vec3 r = reflect(-v, n);
            if (dot(r, face_ng) <= 0.0) r -= 2.0 * dot(r, face_ng) * face_ng;
            return abs(dot(r, face_ng)) < 1e-7 ? vec3(0.0) : normalize(r);
        }
        weight *= b.tint;
        passed_through = true;
        return -v;
    }
    vec3 t, bt;
    basis(n, t, bt);
    vec3 m = n;
    if (!smooth_surface) {
        vec3 vl = vec3(dot(v, t), dot(v, bt), dot(v, n));
        vec3 ml = sample_ggx_vndf(vl, b.alpha, vec2(rnd(), rnd()));
        m = normalize(t * ml.x + bt * ml.y + n * ml.z);
    }
    float cos_i = dot(v, m);
    if (cos_i <= 0.0) return vec3(0.0);
    float eta = b.thin ? b.ior : (entering ? b.ior : 1.0 / b.ior);  // n_t / n_i
    float F = fresnel_dielectric(cos_i, eta);
    vec3 l;
    if (rnd() < F) {
        l = reflect(-v, m);
        if (dot(l, face_ng) <= 0.0) l -= 2.0 * dot(l, face_ng) * face_ng;
    } else {
        if (b.thin) {
            l = reflect(-v, m);
            l = l - 2.0 * dot(l, face_ng) * face_ng;  // mirrored through the shell: passes straight on
        } else {
            l = refract(-v, m, 1.0 / eta);
            if (dot(l, l) == 0.0) return vec3(0.0);
            medium = entering ? b.absorption : vec3(0.0);
        }
        if (dot(l, face_ng) >= 0.0) l -= 2.0 * dot(l, face_ng) * face_ng;
        weight *= b.tint;
    }
    if (abs(dot(l, face_ng)) < 1e-7) return vec3(0.0);  // exactly tangent: nowhere to go
    return normalize(l);
}

void main() {
    uvec2 pixel = gl_GlobalInvocationID.xy;
    if (pixel.x >= pc.width || pixel.y >= pc.height) return;
    rng_state = pcg(pixel.x + pc.width * pixel.y) ^ pcg(pc.sample_index * 9781u + pc.seed * 6271u + 1u);

    vec2 jitter = vec2(rnd(), rnd());
    vec2 ndc = (vec2(pixel) + jitter) / vec2(pc.width, pc.height) * 2.0 - 1.0;
    vec3 origin = pc.camera_position.xyz;
    vec3 direction = normalize(pc.camera_forward.xyz + ndc.x * pc.camera_right.xyz - ndc.y * pc.camera_up.xyz);

    vec3 radiance = vec3(0.0);
    vec3 throughput = vec3(1.0);
    vec3 first_albedo = vec3(0.0);
    vec3 first_normal = vec3(0.0);
    vec3 medium = vec3(0.0);   // absorption coefficient along the current ray (inside a volume)
    float prev_pdf = 0.0;      // solid-angle pdf of the last BSDF sample
    bool prev_nee = false;     // the last vertex did next-event estimation (MIS applies to what it finds)
    vec3 nee_origin = origin;  // where it did (the path may since have passed through thin shells)
    uint passes = 0u;          // straight pass-throughs of shadow-transparent shells since then
    bool light_only = (pc.flags & FLAG_LIGHT_ONLY) != 0u;
    bool nee = (pc.flags & FLAG_NEE) != 0u && scene_header.emissive_count > 0u;
    bool env_nee = (pc.flags & FLAG_NEE) != 0u && (scene_header.env_flags & SCENE_ENV_SAMPLEABLE) != 0u;
    float eps = scene_header.ray_epsilon;
    bool aux_done = false;

    for (uint bounce = 0u; bounce <= pc.max_bounces; ++bounce) {
        SceneHit hit;
        if (!scene_trace_closest(origin, direction, 0.0, 1e30, hit)) {
            vec3 le = scene_env_radiance(direction);
            float w = 1.0;
            if (env_nee && prev_nee) w = light_only ? 0.0 : power_heuristic(prev_pdf, scene_env_pdf(direction));
            radiance += throughput * le * w;
            if (!aux_done) first_albedo = clamp(le, 0.0, 1.0);
            break;
        }
        if (any(greaterThan(medium, vec3(0.0)))) throughput *= exp(-medium * hit.t);
        SceneSurface s = scene_surface(origin, direction, hit);
        Bsdf b = material_at(s, scene_materials[s.material].transmission > 0.0 ? rnd() : 1.0);
        vec3 ng = s.geometric_normal;
        bool front = dot(ng, direction) < 0.0;
        // Emission (one-sided, geometric-normal side), MIS-weighted against NEE.
        if (front && any(greaterThan(b.emission, vec3(0.0)))) {
            float w = 1.0;
            if (nee && prev_nee && s.emissive != SCENE_INVALID_INDEX) {
                w = light_only ? 0.0 : power_heuristic(prev_pdf, light_pdf(s.emissive, nee_origin, s.position, ng));
            }
            radiance += throughput * b.emission * w;
        }
        vec3 n = s.shading_normal;
        vec3 face_ng = front ? ng : -ng;
        if (dot(n, face_ng) < 0.0) n = -n;  // two-sided shading
        int normal_texture = scene_materials[s.material].normal_texture;
        if (normal_texture >= 0 && s.tangent.w != 0.0) {
            vec3 tn = sample_texture(normal_texture, material_uv(s.material, SCENE_SLOT_NORMAL, s.uv)).xyz * 2.0 - 1.0;
            tn.xy *= scene_materials[s.material].normal_scale;
            vec3 t = normalize(s.tangent.xyz - n * dot(n, s.tangent.xyz));
            vec3 bt = s.tangent.w * cross(n, t);
            vec3 mapped = normalize(t * tn.x + bt * tn.y + n * tn.z);
            if (dot(mapped, face_ng) > 0.0) n = mapped;
        }
        vec3 v = -direction;

        if (b.dielectric) {
            // Delta or rough dielectric: sampled only (no next-event estimation at this vertex).
            if (!aux_done) {  // OIDN: the specular colour of the first (delta) specular surface
                first_albedo = clamp(b.tint, 0.0, 1.0);
                first_normal = n;
                aux_done = true;
            }
            // A straight pass-through a shadow-transparent shell (which next-event estimation saw
            // through) is no vertex for MIS and the bounce limit: the path goes on as if the
            // shell were not there, with the last opaque vertex's pdf.
            bool shadow_transparent = (scene_materials[s.material].flags & SCENE_MATERIAL_SHADOW_TRANSPARENT) != 0u;
            if (bounce == pc.max_bounces && !shadow_transparent) break;
            vec3 weight = vec3(1.0);
            bool passed_through;
            vec3 l = sample_dielectric(b, n, face_ng, v, front, weight, medium, passed_through);
            if (dot(l, l) == 0.0) break;
            throughput *= weight;
            bool seen_through = shadow_transparent && passed_through && prev_nee && passes < SCENE_MAX_SHADOW_WALLS;
            if (seen_through) {
                ++passes;
                --bounce;  // >= 1: prev_nee needs an opaque vertex before; the loop's ++ restores it
            } else {
                if (bounce == pc.max_bounces) break;
                prev_nee = false;
            }
            origin = s.position + (dot(l, face_ng) > 0.0 ? face_ng : -face_ng) * eps;
            direction = l;
        } else {
            if (!aux_done) {
                first_albedo = clamp(b.diffuse + b.f0 * (1.0 - b.alpha), 0.0, 1.0);
                first_normal = n;
                aux_done = true;
            }
            vec3 p = s.position + face_ng * eps;
            // The last vertex: its light would be MIS-weighted against a BSDF sample that is never
            // traced, so it samples nothing (paths of up to max_bounces + 1 segments, each found
            // by both strategies).
            if (bounce == pc.max_bounces) break;

            // Next-event estimation towards one emitter.
            if (nee) {
                uint e = scene_pick_emissive(rnd());
                vec2 bary;
                vec3 ln;
                uint lt_index = scene_emissive[e].triangle;
                vec3 lp = scene_sample_triangle(lt_index, vec2(rnd(), rnd()), bary, ln);
                vec3 to_light = lp - p;
                float dist = length(to_light);
                vec3 l = to_light / dist;
                float cos_l = -dot(ln, l);
                if (cos_l > 0.0 && dot(l, face_ng) > 0.0) {
                    float bsdf_pdf;
                    vec3 f = eval_bsdf(b, n, v, l, bsdf_pdf);
                    vec3 tr = any(greaterThan(f, vec3(0.0))) ? scene_trace_transmittance(p, l, 0.0, dist * (1.0 - 1e-4) - eps)
                                                             : vec3(0.0);
                    if (any(greaterThan(tr, vec3(0.0)))) {
                        SceneTriangleAttributes la = scene_attributes[lt_index];
                        vec2 luv = (1.0 - bary.x - bary.y) * la.uv[0] + bary.x * la.uv[1] + bary.y * la.uv[2];
                        vec3 le = material_emission(scene_triangles[lt_index].material, luv);
                        float lpdf = scene_emissive[e].pdf / scene_emissive[e].area * dist * dist / cos_l;
                        float w = light_only ? 1.0 : power_heuristic(lpdf, bsdf_pdf);
                        radiance += throughput * f * tr * le * (w / lpdf);
                    }
                }
            }
            // Next-event estimation towards the environment map.
            if (env_nee) {
                float lpdf;
                vec3 l = scene_env_sample(vec2(rnd(), rnd()), lpdf);
                if (lpdf > 0.0 && dot(l, face_ng) > 0.0) {
                    float bsdf_pdf;
                    vec3 f = eval_bsdf(b, n, v, l, bsdf_pdf);
                    vec3 tr = any(greaterThan(f, vec3(0.0))) ? scene_trace_transmittance(p, l, 0.0, 1e30) : vec3(0.0);
                    if (any(greaterThan(tr, vec3(0.0)))) {
                        float w = light_only ? 1.0 : power_heuristic(lpdf, bsdf_pdf);
                        radiance += throughput * f * tr * scene_env_radiance(l) * (w / lpdf);
                    }
                }
            }

            // Continue the path by sampling the BSDF.
            vec3 l = sample_bsdf(b, n, v);
            if (dot(l, face_ng) <= 0.0) break;
            float pdf;
            vec3 f = eval_bsdf(b, n, v, l, pdf);
            if (pdf <= 0.0 || !any(greaterThan(f, vec3(0.0)))) break;
            throughput *= f / pdf;
            prev_pdf = pdf;
            prev_nee = true;
            origin = p;
            nee_origin = p;
            passes = 0u;
            direction = l;
        }
        if (bounce >= 3u) {
            float q = min(max(throughput.r, max(throughput.g, throughput.b)), 0.95);
            if (rnd() >= q) break;
            throughput /= q;
        }
    }

    if (any(isnan(radiance)) || any(isinf(radiance))) radiance = vec3(0.0);
    if (pc.firefly_clamp > 0.0) {
        float lum = dot(radiance, vec3(0.2126, 0.7152, 0.0722));
        if (lum > pc.firefly_clamp) radiance *= pc.firefly_clamp / lum;
    }
    ivec2 coord = ivec2(pixel);
    if (pc.sample_index == 0u) {
        imageStore(accumulation, coord, vec4(radiance, 1.0));
        imageStore(aux_albedo, coord, vec4(first_albedo, 1.0));
        imageStore(aux_normal, coord, vec4(first_normal, 1.0));
    } else {
        float w = 1.0 / float(pc.sample_index + 1u);
        imageStore(accumulation, coord, vec4(mix(imageLoad(accumulation, coord).rgb, radiance, w), 1.0));
        imageStore(aux_albedo, coord, vec4(mix(imageLoad(aux_albedo, coord).rgb, first_albedo, w), 1.0));
        imageStore(aux_normal, coord, vec4(mix(imageLoad(aux_normal, coord).rgb, first_normal, w), 1.0));
    }
}
