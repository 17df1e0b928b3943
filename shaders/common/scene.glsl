// Scene buffers of the compute path tracer and the ray queries over them. The C++ side that fills
// them is framework/gpu_scene.h (flatten_scene); every struct here mirrors one there, field by
// field, with sizes and offsets pinned by static_assert.
//
// Contract:
// - Descriptor set HIMALAYA_SCENE_SET (default 3), all std430 readonly storage buffers:
//     0 scene_nodes       SceneBvhNode[]             BVH, depth-first, root = node 0
//     1 scene_triangles   SceneTriangle[]            v0, e1 = v1 - v0, e2 = v2 - v0, material, emitter
//     2 scene_materials   SceneMaterial[]
//     3 scene_emissive    SceneEmissiveTriangle[]    emitters + selection CDF for next-event estimation
//     4 scene_spheres     SceneSphere[]              exact spheres
//     5 scene_header      SceneHeader                counts (arrays may hold one dummy when a count is 0)
//     6 scene_attributes  SceneTriangleAttributes[]  per-vertex normals/tangents/uvs, same index as 1
//     7 scene_env_texels  float[]                    lat-long environment map, RGB, row 0 at the top
//     8 scene_env_conditional uint[]                 its per-row alias tables
//     9 scene_env_marginal uint[]                    its alias table over rows
//   Environment (scene_env_radiance, scene_env_sample, scene_env_pdf): see gpu_scene.h.
// - World space, scene units (Cornell box: mm; furnace and glTF: m). Use scene_header.ray_epsilon
//   to offset secondary-ray origins along the geometric normal.
// - Winding: geometric normal = normalize(cross(e1, e2)). Every surface is two-sided for
//   intersection and reflection (flip normals towards the incoming ray yourself); an emitter emits
//   only on its geometric-normal side. Shading normals are unit and unflipped.
// - Hits count for t in the open interval (t_min, t_max); directions need not be unit length.
// - Materials: texture indices index the Set 1 texture array, -1 = none; base colour and emissive
//   textures are sRGB (sample an sRGB view or decode), metallic = B, roughness = G of their texture.
// - Emitters: pick one with scene_pick_emissive(u) (probability pdf: half by power, half one light
//   uniformly, then by power within it; scene/gpu_scene.h), then a point with
//   scene_sample_triangle(); the area density of the point is pdf / area.
#ifndef HIMALAYA_SCENE_GLSL
#define HIMALAYA_SCENE_GLSL

#ifndef HIMALAYA_SCENE_SET
#define HIMALAYA_SCENE_SET 3
#endif

#define SCENE_INVALID_INDEX 0xffffffffu
#define SCENE_TRIANGLE_HAS_TANGENTS 1u
// The CPU builder guarantees depth <= 64 (kBvhMaxDepth), so this stack never overflows.
#define SCENE_BVH_STACK_SIZE 64
// 1 + 2 gamma(3): box exits are widened by this so rounding never culls a box the triangle test
// would hit (Ize 2013). Same constant as the CPU traversal (bvh.cpp).
#define SCENE_BOX_EXIT_SCALE 1.0000004
#define SCENE_TINY_DIRECTION 1e-12

#define SCENE_HIT_NONE 0u
#define SCENE_HIT_TRIANGLE 1u
#define SCENE_HIT_SPHERE 2u

struct SceneHeader {
    uint node_count;       // 0: no triangles
    uint triangle_count;
    uint material_count;
    uint emissive_count;   // 0: no emitters, skip next-event estimation
    uint sphere_count;
    uint texture_count;
    uint bvh_depth;
    uint reserved;
    vec3 bounds_min;
    float ray_epsilon;     // scale-aware origin offset for secondary rays
    vec3 bounds_max;
    float emissive_power;  // total emitted power of the emitters (pi × luminance × area summed)
    vec4 environment_radiance;  // rgb uniform environment radiance (no map)
    uint env_width;
    uint env_height;
    float env_rotation_cos;
    float env_rotation_sin;
    float env_intensity;
    uint env_flags;        // SCENE_ENV_HAS_MAP | SCENE_ENV_SAMPLEABLE
    uint flags;            // SCENE_HAS_SHADOW_TRANSPARENT
    uint env_reserved1;
};
#define SCENE_ENV_HAS_MAP 1u
#define SCENE_ENV_SAMPLEABLE 2u

// Interior (count == 0): left child = this index + 1, right child = first.
// Leaf (count in 1..4): triangles [first, first + count).
struct SceneBvhNode {
    vec3 bounds_min;
    uint first;
    vec3 bounds_max;
    uint count;
};

struct SceneTriangle {
    vec3 v0;
    uint material;  // index into scene_materials
    vec3 e1;        // v1 - v0
    uint emissive;  // index into scene_emissive, or SCENE_INVALID_INDEX
    vec3 e2;        // v2 - v0
    uint flags;     // SCENE_TRIANGLE_HAS_TANGENTS
};

struct SceneTriangleAttributes {
    vec4 normal[3];   // xyz unit shading normal at v0, v1, v2
    vec4 tangent[3];  // xyz unit tangent, w bitangent sign (bitangent = w cross(n, t)); 0 if none
    vec2 uv[3];
    vec2 padding;
};

struct SceneMaterial {
    vec3 base_color;   // linear; albedo (dielectric) or F0 (metal)
    float metallic;
    vec3 emission;     // emitted radiance, linear RGB
    float roughness;   // perceptual; GGX alpha = roughness^2
    int base_color_texture;
    int metallic_roughness_texture;
    int normal_texture;
    int emissive_texture;
    float normal_scale;
    float specular;    // dielectric F0 = 0.04 * specular (0: pure Lambertian)
    int transmission_texture;
    uint flags;        // SCENE_MATERIAL_THIN_WALLED
    vec3 absorption;   // Beer's law coefficient per scene unit
    float transmission;
    float ior;
    uint reserved0;
    uint reserved1;
    uint reserved2;
    vec4 uv_transform[10];  // slot k: [2k] = 2x2 columns (xy, zw), [2k + 1].xy = offset
};
#define SCENE_MATERIAL_THIN_WALLED 1u
#define SCENE_MATERIAL_SHADOW_TRANSPARENT 2u  // see kGpuMaterialShadowTransparent
// Walls of shadow-transparent shells a shadow ray sees through (more: blocked); the path tracer's
// straight pass-throughs after one opaque vertex stop counting for MIS at the same number.
#define SCENE_MAX_SHADOW_WALLS 16u
#define SCENE_HAS_SHADOW_TRANSPARENT 1u  // GpuSceneHeader::flags: some material is shadow-transparent
// Whether scene_trace_transmittance may see through shells (false: always the any-hit walk).
layout(constant_id = 101) const bool kSceneShadowTransparency = true;
#define SCENE_SLOT_BASE_COLOR 0
#define SCENE_SLOT_METALLIC_ROUGHNESS 1
#define SCENE_SLOT_NORMAL 2
#define SCENE_SLOT_EMISSIVE 3
#define SCENE_SLOT_TRANSMISSION 4

struct SceneEmissiveTriangle {
    uint triangle;  // index into scene_triangles
    float area;     // scene units^2
    float pdf;      // probability of choosing this emitter
    float cdf;      // inclusive running sum of pdf; the last is exactly 1
};

struct SceneSphere {
    vec3 center;
    float radius;
    uint material;
    uint reserved0;
    uint reserved1;
    uint reserved2;
};

layout(set = HIMALAYA_SCENE_SET, binding = 0, std430) readonly buffer SceneNodeBuffer {
    SceneBvhNode scene_nodes[];
};
layout(set = HIMALAYA_SCENE_SET, binding = 1, std430) readonly buffer SceneTriangleBuffer {
    SceneTriangle scene_triangles[];
};
layout(set = HIMALAYA_SCENE_SET, binding = 2, std430) readonly buffer SceneMaterialBuffer {
    SceneMaterial scene_materials[];
};
layout(set = HIMALAYA_SCENE_SET, binding = 3, std430) readonly buffer SceneEmissiveBuffer {
    SceneEmissiveTriangle scene_emissive[];
};
layout(set = HIMALAYA_SCENE_SET, binding = 4, std430) readonly buffer SceneSphereBuffer {
    SceneSphere scene_spheres[];
};
layout(set = HIMALAYA_SCENE_SET, binding = 5, std430) readonly buffer SceneHeaderBuffer {
    SceneHeader scene_header;
};
layout(set = HIMALAYA_SCENE_SET, binding = 6, std430) readonly buffer SceneAttributeBuffer {
    SceneTriangleAttributes scene_attributes[];
};
layout(set = HIMALAYA_SCENE_SET, binding = 7, std430) readonly buffer SceneEnvTexelBuffer {
    float scene_env_texels[];
};
// Alias tables: 3 words per entry (threshold as float bits, alias index, probability as float bits).
layout(set = HIMALAYA_SCENE_SET, binding = 8, std430) readonly buffer SceneEnvConditionalBuffer {
    uint scene_env_conditional[];
};
layout(set = HIMALAYA_SCENE_SET, binding = 9, std430) readonly buffer SceneEnvMarginalBuffer {
    uint scene_env_marginal[];
};

// Result of a ray query. Triangles: barycentrics (u, v) weight v1 and v2 (position =
// v0 + u e1 + v e2). Spheres: barycentrics unused.
struct SceneHit {
    float t;
    vec2 barycentrics;
    uint primitive;  // triangle or sphere index
    uint kind;       // SCENE_HIT_*
};

// Everything a shader needs about a hit point.
struct SceneSurface {
    vec3 position;
    vec3 geometric_normal;  // unit; triangles: cross(e1, e2) side, spheres: outward
    vec3 shading_normal;    // unit interpolated vertex normal (= geometric for spheres); unflipped
    vec4 tangent;           // xyz unit, w bitangent sign; 0 when the triangle has none
    vec2 uv;
    uint material;
    uint emissive;          // index into scene_emissive or SCENE_INVALID_INDEX (always for spheres)
};

vec3 scene_safe_inverse(vec3 d) {
    vec3 s = mix(vec3(-SCENE_TINY_DIRECTION), vec3(SCENE_TINY_DIRECTION), greaterThanEqual(d, vec3(0.0)));
    return 1.0 / mix(d, s, lessThan(abs(d), vec3(SCENE_TINY_DIRECTION)));
}

// Slab test against [bmin, bmax]; on a hit t_enter is the entry distance (>= t_min).
bool scene_intersect_box(vec3 bmin, vec3 bmax, vec3 origin, vec3 inv_direction, float t_min, float t_max,
                         out float t_enter) {
    vec3 t0 = (bmin - origin) * inv_direction;
    vec3 t1 = (bmax - origin) * inv_direction;
    vec3 tn = min(t0, t1);
    vec3 tf = max(t0, t1);
    t_enter = max(max(tn.x, tn.y), max(tn.z, t_min));
    float t_exit = min(min(min(tf.x, tf.y), tf.z) * SCENE_BOX_EXIT_SCALE, t_max);
    return t_enter <= t_exit;
}

// Möller-Trumbore, two-sided; the same arithmetic as intersect_triangle() in bvh.cpp.
bool scene_intersect_triangle(vec3 origin, vec3 direction, vec3 v0, vec3 e1, vec3 e2, float t_min, float t_max,
                              out float t, out vec2 barycentrics) {
    t = 0.0;
    barycentrics = vec2(0.0);
    vec3 p = cross(direction, e2);
    float det = dot(e1, p);
    if (det == 0.0) return false;
    float inv_det = 1.0 / det;
    vec3 s = origin - v0;
    float u = dot(s, p) * inv_det;
    if (!(u >= 0.0 && u <= 1.0)) return false;
    vec3 q = cross(s, e1);
    float v = dot(direction, q) * inv_det;
    if (!(v >= 0.0 && u + v <= 1.0)) return false;
    t = dot(e2, q) * inv_det;
    barycentrics = vec2(u, v);
    return t > t_min && t < t_max;
}

// Both ray parameters where the line meets the sphere (t_near <= t_far; false if it misses), in
// the numerically stable form of Ray Tracing Gems ch. 7 (discriminant from the perpendicular
// distance). t_near may be +-inf when the origin is at the center on a tangent.
bool scene_sphere_roots(vec3 origin, vec3 direction, SceneSphere sphere, out float t_near, out float t_far) {
    t_near = 0.0;
    t_far = 0.0;
    vec3 f = origin - sphere.center;
    float a = dot(direction, direction);
    float b = -dot(f, direction);
    vec3 perp = f + (b / a) * direction;
    float r2 = sphere.radius * sphere.radius;
    float disc = a * (r2 - dot(perp, perp));
    if (disc < 0.0) return false;
    float root = sqrt(disc);
    float qq = b + (b >= 0.0 ? root : -root);
    float c = dot(f, f) - r2;
    float ta = c / qq;  // may be +-inf when qq == 0 (origin at the center on a tangent)
    float tb = qq / a;
    t_near = min(ta, tb);
    t_far = max(ta, tb);
    return true;
}

// Nearest sphere intersection in (t_min, t_max), from outside or inside.
bool scene_intersect_sphere(vec3 origin, vec3 direction, SceneSphere sphere, float t_min, float t_max,
                            out float t) {
    t = 0.0;
    float t_near;
    float t_far;
    if (!scene_sphere_roots(origin, direction, sphere, t_near, t_far)) return false;
    if (t_near > t_min && t_near < t_max) {
        t = t_near;
        return true;
    }
    if (t_far > t_min && t_far < t_max) {
        t = t_far;
        return true;
    }
    return false;
}

// Closest hit among spheres and BVH triangles in (t_min, t_max). Returns false (hit.kind =
// SCENE_HIT_NONE, hit.t = t_max) when nothing is hit.
bool scene_trace_closest(vec3 origin, vec3 direction, float t_min, float t_max, out SceneHit hit) {
    hit.t = t_max;
    hit.barycentrics = vec2(0.0);
    hit.primitive = SCENE_INVALID_INDEX;
    hit.kind = SCENE_HIT_NONE;

    for (uint i = 0u; i < scene_header.sphere_count; ++i) {
        float t;
        if (scene_intersect_sphere(origin, direction, scene_spheres[i], t_min, hit.t, t)) {
            hit.t = t;
            hit.primitive = i;
            hit.kind = SCENE_HIT_SPHERE;
        }
    }
    if (scene_header.node_count == 0u) return hit.kind != SCENE_HIT_NONE;

    vec3 inv_direction = scene_safe_inverse(direction);
    float t_enter;
    if (!scene_intersect_box(scene_nodes[0].bounds_min, scene_nodes[0].bounds_max, origin, inv_direction, t_min,
                             hit.t, t_enter)) {
        return hit.kind != SCENE_HIT_NONE;
    }
    uint stack_node[SCENE_BVH_STACK_SIZE];
    float stack_t[SCENE_BVH_STACK_SIZE];
    uint size = 0u;
    uint node = 0u;
    for (;;) {
        SceneBvhNode n = scene_nodes[node];
        bool descend = false;
        if (n.count > 0u) {
            for (uint i = n.first; i < n.first + n.count; ++i) {
                SceneTriangle tri = scene_triangles[i];
                float t;
                vec2 bary;
                if (scene_intersect_triangle(origin, direction, tri.v0, tri.e1, tri.e2, t_min, hit.t, t, bary)) {
                    hit.t = t;
                    hit.barycentrics = bary;
                    hit.primitive = i;
                    hit.kind = SCENE_HIT_TRIANGLE;
                }
            }
        } else {
            uint near_node = node + 1u;
            uint far_node = n.first;
            float t_near;
            float t_far;
            bool hit_near = scene_intersect_box(scene_nodes[near_node].bounds_min, scene_nodes[near_node].bounds_max,
                                                origin, inv_direction, t_min, hit.t, t_near);
            bool hit_far = scene_intersect_box(scene_nodes[far_node].bounds_min, scene_nodes[far_node].bounds_max,
                                               origin, inv_direction, t_min, hit.t, t_far);
            if (hit_near && hit_far) {
                if (t_far < t_near) {
                    uint swap_node = near_node;
                    near_node = far_node;
                    far_node = swap_node;
                    float swap_t = t_near;
                    t_near = t_far;
                    t_far = swap_t;
                }
                if (size < SCENE_BVH_STACK_SIZE) {
                    stack_node[size] = far_node;
                    stack_t[size] = t_far;
                    ++size;
                }
                node = near_node;
                descend = true;
            } else if (hit_near || hit_far) {
                node = hit_near ? near_node : far_node;
                descend = true;
            }
        }
        if (descend) continue;
        bool next = false;
        while (size > 0u) {
            --size;
            if (stack_t[size] <= hit.t) {
                node = stack_node[size];
                next = true;
                break;
            }
        }
        if (!next) break;
    }
    return hit.kind != SCENE_HIT_NONE;
}

// Exact Fresnel reflectance of a dielectric interface for cos_i (> 0) and eta = n_t / n_i; 1 under
// total internal reflection.
float fresnel_dielectric(float cos_i, float eta) {
    float sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if (sin2_t >= 1.0) return 1.0;
    float cos_t = sqrt(1.0 - sin2_t);
    float rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    float rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    return 0.5 * (rs * rs + rp * rp);
}

bool scene_shadow_transparent(uint m) {
    return (scene_materials[m].flags & SCENE_MATERIAL_SHADOW_TRANSPARENT) != 0u;
}

// What a shadow ray keeps crossing shadow-transparent material `m` (a smooth thin shell) at |cos|
// `cos_g` to its geometric normal: the expected weight of the path tracer's straight
// pass-through, transmission weight × (1 − F) × base colour.
vec3 scene_surface_transmittance(uint m, float cos_g) {
    float t_w = (1.0 - scene_materials[m].metallic) * scene_materials[m].transmission;
    return scene_materials[m].base_color * (t_w * (1.0 - fresnel_dielectric(max(cos_g, 1e-6), scene_materials[m].ior)));
}

// Transmittance of the segment (t_min, t_max): 0 as soon as an opaque surface blocks it (or more
// than SCENE_MAX_SHADOW_WALLS transparent walls), else the product of scene_surface_transmittance
// over every surface it crosses (each hit once: both walls of a shell). Shadow rays: for a light
// sample at distance d along a unit direction, pass t_max = d × (1 - small) or d - ray_epsilon.
// True if anything blocks the segment (t_min, t_max), as the CPU Bvh::occluded: visibility rays.
// Shadow rays use scene_trace_transmittance (shadow-transparent shells let light through).
bool scene_trace_occluded(vec3 origin, vec3 direction, float t_min, float t_max) {
#define SCENE_WALK_SPHERE_HIT(sphere, t) return true
#define SCENE_WALK_TRIANGLE_HIT(tri) return true
#define SCENE_WALK_DONE false
#include "scene_walk.glsl"
#undef SCENE_WALK_SPHERE_HIT
#undef SCENE_WALK_TRIANGLE_HIT
#undef SCENE_WALK_DONE
}

vec3 scene_trace_transmittance(vec3 origin, vec3 direction, float t_min, float t_max) {
    // Without shadow-transparent materials the first hit ends it: the lighter any-hit walk (a
    // pipeline specialized with kSceneShadowTransparency = false has no other code: the
    // transmittance walk's registers cost ~10 % of the path tracer even where it never runs).
    if (!kSceneShadowTransparency || (scene_header.flags & SCENE_HAS_SHADOW_TRANSPARENT) == 0u) {
        return scene_trace_occluded(origin, direction, t_min, t_max) ? vec3(0.0) : vec3(1.0);
    }
    vec3 transmittance = vec3(1.0);
    vec3 unit = normalize(direction);
    uint walls = 0u;
#define SCENE_WALK_CROSS(m, ng)                                                              \
    if (!scene_shadow_transparent(m)) return vec3(0.0);                                      \
    transmittance *= scene_surface_transmittance(m, abs(dot(ng, unit)));                     \
    if (all(equal(transmittance, vec3(0.0))) || ++walls > SCENE_MAX_SHADOW_WALLS) return vec3(0.0)
#define SCENE_WALK_SPHERE_HIT(sphere, t) \
    SCENE_WALK_CROSS(sphere.material, normalize(origin + t * direction - sphere.center))
#define SCENE_WALK_TRIANGLE_HIT(tri) SCENE_WALK_CROSS(tri.material, normalize(cross(tri.e1, tri.e2)))
#define SCENE_WALK_DONE transmittance
#include "scene_walk.glsl"
#undef SCENE_WALK_CROSS
#undef SCENE_WALK_SPHERE_HIT
#undef SCENE_WALK_TRIANGLE_HIT
#undef SCENE_WALK_DONE
}

// Surface data at a hit returned by scene_trace_closest (hit.kind != SCENE_HIT_NONE).
SceneSurface scene_surface(vec3 origin, vec3 direction, SceneHit hit) {
    SceneSurface s;
    if (hit.kind == SCENE_HIT_SPHERE) {
        SceneSphere sphere = scene_spheres[hit.primitive];
        vec3 n = normalize(origin + hit.t * direction - sphere.center);
        s.position = sphere.center + sphere.radius * n;
        s.geometric_normal = n;
        s.shading_normal = n;
        s.tangent = vec4(0.0);
        s.uv = vec2(atan(n.z, n.x) * (0.5 / 3.14159265358979) + 0.5, acos(clamp(n.y, -1.0, 1.0)) / 3.14159265358979);
        s.material = sphere.material;
        s.emissive = SCENE_INVALID_INDEX;
        return s;
    }
    SceneTriangle tri = scene_triangles[hit.primitive];
    SceneTriangleAttributes attr = scene_attributes[hit.primitive];
    float u = hit.barycentrics.x;
    float v = hit.barycentrics.y;
    float w = 1.0 - u - v;
    s.position = tri.v0 + u * tri.e1 + v * tri.e2;
    s.geometric_normal = normalize(cross(tri.e1, tri.e2));
    vec3 n = w * attr.normal[0].xyz + u * attr.normal[1].xyz + v * attr.normal[2].xyz;
    float len = length(n);
    s.shading_normal = len > 0.0 ? n / len : s.geometric_normal;
    if ((tri.flags & SCENE_TRIANGLE_HAS_TANGENTS) != 0u) {
        vec3 t = w * attr.tangent[0].xyz + u * attr.tangent[1].xyz + v * attr.tangent[2].xyz;
        float tlen = length(t);
        s.tangent = tlen > 0.0 ? vec4(t / tlen, attr.tangent[0].w) : vec4(0.0);
    } else {
        s.tangent = vec4(0.0);
    }
    s.uv = w * attr.uv[0] + u * attr.uv[1] + v * attr.uv[2];
    s.material = tri.material;
    s.emissive = tri.emissive;
    return s;
}

// Index into scene_emissive of the emitter whose CDF interval holds u in [0, 1); requires
// scene_header.emissive_count > 0.
uint scene_pick_emissive(float u) {
    uint lo = 0u;
    uint hi = scene_header.emissive_count - 1u;
    while (lo < hi) {
        uint mid = (lo + hi) / 2u;
        if (u < scene_emissive[mid].cdf) {
            hi = mid;
        } else {
            lo = mid + 1u;
        }
    }
    return lo;
}

// Uniform point on triangle `triangle` from two uniform numbers in [0, 1); returns the position
// and its barycentrics (weights of v1, v2) and the unit geometric normal (emitting side).
vec3 scene_sample_triangle(uint triangle, vec2 u, out vec2 barycentrics, out vec3 geometric_normal) {
    SceneTriangle tri = scene_triangles[triangle];
    float su = sqrt(u.x);
    barycentrics = vec2(1.0 - su, u.y * su);
    geometric_normal = normalize(cross(tri.e1, tri.e2));
    return tri.v0 + barycentrics.x * tri.e1 + barycentrics.y * tri.e2;
}

// ---- environment -----------------------------------------------------------------------------
// Map space: the map turned by -rotation about +y (Environment::rotation_degrees).
vec3 scene_env_to_map(vec3 d) {
    float c = scene_header.env_rotation_cos;
    float s = scene_header.env_rotation_sin;
    return vec3(c * d.x - s * d.z, d.y, s * d.x + c * d.z);
}
vec3 scene_env_from_map(vec3 d) {
    float c = scene_header.env_rotation_cos;
    float s = scene_header.env_rotation_sin;
    return vec3(c * d.x + s * d.z, d.y, -s * d.x + c * d.z);
}

// Lat-long coordinates of map-space direction m (EnvironmentMap's convention).
vec2 scene_env_uv(vec3 m) {
    float u = atan(m.z, m.x) * (0.5 / 3.14159265358979);
    if (u < 0.0) u += 1.0;
    return vec2(u, acos(clamp(m.y, -1.0, 1.0)) / 3.14159265358979);
}

vec3 scene_env_texel(uint x, uint y) {
    uint i = (y * scene_header.env_width + x) * 3u;
    return vec3(scene_env_texels[i], scene_env_texels[i + 1u], scene_env_texels[i + 2u]);
}

// Radiance arriving from direction `d` (unit, world space): bilinear in the map (x wraps, y clamps).
vec3 scene_env_radiance(vec3 d) {
    if ((scene_header.env_flags & SCENE_ENV_HAS_MAP) == 0u) return scene_header.environment_radiance.rgb;
    vec2 uv = scene_env_uv(scene_env_to_map(d));
    uint w = scene_header.env_width;
    uint h = scene_header.env_height;
    float u = uv.x;
    float v = uv.y;
    float fx = u * float(w) - 0.5;
    float fy = clamp(v * float(h) - 0.5, 0.0, float(h - 1u));
    float x0f = floor(fx);
    float tx = fx - x0f;
    int x0 = int(x0f);
    uint xa = uint((x0 % int(w) + int(w)) % int(w));
    uint xb = (xa + 1u) % w;
    uint ya = uint(floor(fy));
    uint yb = min(ya + 1u, h - 1u);
    float ty = fy - float(ya);
    vec3 top = mix(scene_env_texel(xa, ya), scene_env_texel(xb, ya), tx);
    vec3 bottom = mix(scene_env_texel(xa, yb), scene_env_texel(xb, yb), tx);
    return mix(top, bottom, ty) * scene_header.env_intensity;
}

// Alias-table pick among n entries starting at word `first` (3 words each); `rest` receives the
// fraction of u left for placing the sample inside the entry (EnvironmentDistribution).
uint scene_env_pick(bool marginal, uint first, uint n, float u, out float rest) {
    float scaled = u * float(n);
    uint i = min(uint(scaled), n - 1u);
    float f = clamp(scaled - float(i), 0.0, 1.0);
    uint base = first + 3u * i;
    float threshold = uintBitsToFloat(marginal ? scene_env_marginal[base] : scene_env_conditional[base]);
    uint alias = marginal ? scene_env_marginal[base + 1u] : scene_env_conditional[base + 1u];
    if (f < threshold) {
        rest = threshold > 0.0 ? f / threshold : 0.5;
        return i;
    }
    rest = threshold < 1.0 ? clamp((f - threshold) / (1.0 - threshold), 0.0, 1.0) : 0.5;
    return alias;
}

float scene_env_probability(bool marginal, uint index) {
    return uintBitsToFloat(marginal ? scene_env_marginal[3u * index + 2u] : scene_env_conditional[3u * index + 2u]);
}

// Direction (world space) sampled from the map's distribution for uniform `u`, its solid-angle
// pdf in `pdf` (0: unusable sample). Requires SCENE_ENV_SAMPLEABLE.
vec3 scene_env_sample(vec2 u, out float pdf) {
    uint w = scene_header.env_width;
    uint h = scene_header.env_height;
    float fy;
    float fx;
    uint y = scene_env_pick(true, 0u, h, u.y, fy);
    uint x = scene_env_pick(false, 3u * y * w, w, u.x, fx);
    fx = clamp(fx, 1e-3, 1.0 - 1e-3);  // off the texel's edges (see environment_sampling.cpp)
    fy = clamp(fy, 1e-3, 1.0 - 1e-3);
    float phi = 2.0 * 3.14159265358979 * (float(x) + fx) / float(w);
    float theta = 3.14159265358979 * (float(y) + fy) / float(h);
    float sin_theta = sin(theta);
    vec3 m = vec3(sin_theta * cos(phi), cos(theta), sin_theta * sin(phi));
    float p = scene_env_probability(true, y) * scene_env_probability(false, y * w + x);
    pdf = sin_theta > 0.0 ? p * float(w) * float(h) / (2.0 * 3.14159265358979 * 3.14159265358979 * sin_theta) : 0.0;
    return scene_env_from_map(m);
}

// Solid-angle pdf with which scene_env_sample picks world direction `d` (unit).
float scene_env_pdf(vec3 d) {
    if ((scene_header.env_flags & SCENE_ENV_SAMPLEABLE) == 0u) return 0.0;
    vec3 m = scene_env_to_map(d);
    vec2 uv = scene_env_uv(m);
    uint w = scene_header.env_width;
    uint h = scene_header.env_height;
    uint x = min(uint(uv.x * float(w)), w - 1u);
    uint y = min(uint(uv.y * float(h)), h - 1u);
    float sin_theta = length(m.xz);  // precise near the poles
    if (!(sin_theta > 0.0)) return 0.0;
    return scene_env_probability(true, y) * scene_env_probability(false, y * w + x) * float(w) * float(h) /
           (2.0 * 3.14159265358979 * 3.14159265358979 * sin_theta);
}

#endif
