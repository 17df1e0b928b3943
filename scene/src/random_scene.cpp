#include <himalaya/io/image_io.h>
#include <himalaya/scene/builtin_scenes.h>
#include <himalaya/scene/gltf_loader.h>
#include <himalaya/scene/random_scene.h>
#include "mesh_building.h"

#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <numbers>
#include <set>
#include <string>

#ifndef HIMALAYA_ASSETS_DIR
#define HIMALAYA_ASSETS_DIR ""
#endif

namespace himalaya::scene {

namespace {

using detail::add_quad;
using detail::push_facing;

constexpr float kPi = std::numbers::pi_v<float>;

// ---------------------------------------------------------------------------------------------
// Random numbers: splitmix64 seeding, PCG32 (XSH RR) streams. Only integer arithmetic and exact
// float conversions, so every platform draws the same values.

uint64_t splitmix64(uint64_t& state) {
    uint64_t z = (state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

// The streams: one per aspect, so that a change in how one aspect draws leaves the others alone.
enum class Stream : uint64_t { kLayout = 1, kObjects, kMaterials, kTextures, kLights, kCamera };

class Rng {
public:
    Rng(uint64_t seed, Stream stream) {
        uint64_t s = seed ^ (uint64_t(stream) * 0xd1b54a32d192ed03ull);
        inc_ = (splitmix64(s) << 1) | 1u;
        state_ = splitmix64(s);
        next();
    }
    uint32_t next() {
        const uint64_t old = state_;
        state_ = old * 6364136223846793005ull + inc_;
        const auto xorshifted = uint32_t(((old >> 18u) ^ old) >> 27u);
        const auto rot = uint32_t(old >> 59u);
        return (xorshifted >> rot) | (xorshifted << ((32u - rot) & 31u));
    }
    // Uniform in [0, 1) with 24 bits: exact in float.
    float uniform() { return float(next() >> 8) * (1.0f / 16777216.0f); }
    float range(float a, float b) { return a + (b - a) * uniform(); }
    // Uniform integer in [0, n), unbiased (rejection).
    uint32_t below(uint32_t n) {
        if (n <= 1) return 0;
        const uint32_t limit = uint32_t(-n) % n;
        for (;;) {
            const uint32_t r = next();
            if (r >= limit) return r % n;
        }
    }
    int32_t between(int32_t lo, int32_t hi) { return lo + int32_t(below(uint32_t(hi - lo + 1))); }
    bool chance(float p) { return uniform() < p; }
    // Index drawn with the given weights.
    template <size_t N>
    size_t pick(const std::array<float, N>& weights) {
        float total = 0.0f;
        for (float w : weights) total += w;
        float r = uniform() * total;
        for (size_t i = 0; i < N; ++i) {
            if (r < weights[i]) return i;
            r -= weights[i];
        }
        return N - 1;
    }

private:
    uint64_t state_ = 0;
    uint64_t inc_ = 1;
};

// ---------------------------------------------------------------------------------------------
// Small helpers.

std::string fmt(const char* format, auto... args) {
    char buffer[512];
    std::snprintf(buffer, sizeof(buffer), format, args...);
    return buffer;
}

std::string vec_text(const glm::vec3& v) {
    return fmt("(%.2f, %.2f, %.2f)", double(v.x), double(v.y), double(v.z));
}

// A colour of hue h in [0, 1), saturation s and value v (all linear).
glm::vec3 hsv(float h, float s, float v) {
    const float h6 = (h - std::floor(h)) * 6.0f;
    const int i = int(h6) % 6;
    const float f = h6 - float(int(h6));
    const float p = v * (1.0f - s), q = v * (1.0f - s * f), t = v * (1.0f - s * (1.0f - f));
    switch (i) {
        case 0:
            return {v, t, p};
        case 1:
            return {q, v, p};
        case 2:
            return {p, v, t};
        case 3:
            return {p, q, v};
        case 4:
            return {t, p, v};
        default:
            return {v, p, q};
    }
}

glm::vec3 random_albedo(Rng& rng, float vmin = 0.15f, float vmax = 0.8f) {
    const float h = rng.uniform();
    const float s = rng.chance(0.25f) ? rng.range(0.0f, 0.1f) : rng.range(0.2f, 0.85f);
    return hsv(h, s, rng.range(vmin, vmax));
}

// Light colours of luminance 1: candle to overcast sky.
glm::vec3 light_color(Rng& rng) {
    constexpr std::array<glm::vec3, 6> kColors = {glm::vec3(1.0f, 0.62f, 0.32f), glm::vec3(1.0f, 0.76f, 0.52f),
                                                  glm::vec3(1.0f, 0.88f, 0.75f), glm::vec3(1.0f, 0.97f, 0.94f),
                                                  glm::vec3(0.86f, 0.92f, 1.0f), glm::vec3(0.74f, 0.84f, 1.0f)};
    const glm::vec3 c = kColors[rng.below(uint32_t(kColors.size()))];
    return c / luminance(c);
}

void transform_mesh(Mesh& mesh, const glm::mat4& m) {
    const glm::mat3 r = glm::mat3(m);
    for (Vertex& v : mesh.vertices) {
        v.position = glm::vec3(m * glm::vec4(v.position, 1.0f));
        const glm::vec3 n = r * v.normal;
        if (glm::length(n) > 0.0f) v.normal = glm::normalize(n);
        if (v.tangent != glm::vec4(0.0f)) {
            const glm::vec3 t = r * glm::vec3(v.tangent);
            if (glm::length(t) > 0.0f) v.tangent = glm::vec4(glm::normalize(t), v.tangent.w);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Tessellated shapes, each standing on y = 0 around the y axis; outward normals.

Mesh make_box(glm::vec3 size) {
    Mesh mesh;
    const glm::vec3 h(0.5f * size.x, size.y, 0.5f * size.z);
    const glm::vec3 c(0.0f, 0.5f * size.y, 0.0f);
    auto p = [&](float x, float y, float z) { return glm::vec3(x * h.x, y * h.y, z * h.z); };
    const float uv = 2.0f;  // texture repeats per metre
    add_quad(mesh, {p(-1, 0, -1), p(1, 0, -1), p(1, 0, 1), p(-1, 0, 1)}, c - glm::vec3(0, 10, 0),
             uv * glm::vec2(size.x, size.z));
    add_quad(mesh, {p(-1, 1, -1), p(1, 1, -1), p(1, 1, 1), p(-1, 1, 1)}, c + glm::vec3(0, 10, 0),
             uv * glm::vec2(size.x, size.z));
    add_quad(mesh, {p(-1, 0, -1), p(1, 0, -1), p(1, 1, -1), p(-1, 1, -1)}, c - glm::vec3(0, 0, 10),
             uv * glm::vec2(size.x, size.y));
    add_quad(mesh, {p(-1, 0, 1), p(1, 0, 1), p(1, 1, 1), p(-1, 1, 1)}, c + glm::vec3(0, 0, 10),
             uv * glm::vec2(size.x, size.y));
    add_quad(mesh, {p(-1, 0, -1), p(-1, 0, 1), p(-1, 1, 1), p(-1, 1, -1)}, c - glm::vec3(10, 0, 0),
             uv * glm::vec2(size.z, size.y));
    add_quad(mesh, {p(1, 0, -1), p(1, 0, 1), p(1, 1, 1), p(1, 1, -1)}, c + glm::vec3(10, 0, 0),
             uv * glm::vec2(size.z, size.y));
    return mesh;
}

// A surface of revolution about +y through the profile points (radius, height), with smooth
// normals given per profile point; `cap_bottom` / `cap_top` close it with flat discs.
Mesh make_lathe(const std::vector<glm::vec2>& profile, const std::vector<glm::vec2>& normals, uint32_t segments,
                bool cap_bottom, bool cap_top) {
    Mesh mesh;
    const auto rows = uint32_t(profile.size());
    for (uint32_t i = 0; i < rows; ++i) {
        for (uint32_t j = 0; j <= segments; ++j) {
            const float phi = 2.0f * kPi * float(j) / float(segments);
            const glm::vec3 dir(std::cos(phi), 0.0f, std::sin(phi));
            const glm::vec3 pos = profile[i].x * dir + glm::vec3(0.0f, profile[i].y, 0.0f);
            const glm::vec3 n = glm::normalize(normals[i].x * dir + glm::vec3(0.0f, normals[i].y, 0.0f));
            mesh.vertices.push_back(
                Vertex{pos, n, glm::vec2(float(j) / float(segments), float(i) / float(rows - 1)), glm::vec4(0.0f)});
        }
    }
    auto at = [&](uint32_t i, uint32_t j) { return i * (segments + 1) + j; };
    for (uint32_t i = 0; i + 1 < rows; ++i) {
        for (uint32_t j = 0; j < segments; ++j) {
            const uint32_t a = at(i, j), b = at(i + 1, j), c = at(i + 1, j + 1), d = at(i, j + 1);
            const glm::vec3 out =
                mesh.vertices[a].normal + mesh.vertices[b].normal + mesh.vertices[c].normal + mesh.vertices[d].normal;
            if (glm::length(glm::cross(mesh.vertices[b].position - mesh.vertices[a].position,
                                       mesh.vertices[d].position - mesh.vertices[a].position)) > 0.0f) {
                push_facing(mesh, a, b, d, out);
            }
            if (glm::length(glm::cross(mesh.vertices[c].position - mesh.vertices[b].position,
                                       mesh.vertices[d].position - mesh.vertices[b].position)) > 0.0f) {
                push_facing(mesh, b, c, d, out);
            }
        }
    }
    auto cap = [&](const glm::vec2& ring, float ny) {
        if (ring.x <= 0.0f) return;
        const auto center = uint32_t(mesh.vertices.size());
        const glm::vec3 n(0.0f, ny, 0.0f);
        mesh.vertices.push_back(Vertex{glm::vec3(0.0f, ring.y, 0.0f), n, glm::vec2(0.5f), glm::vec4(0.0f)});
        for (uint32_t j = 0; j <= segments; ++j) {
            const float phi = 2.0f * kPi * float(j) / float(segments);
            const glm::vec3 pos(ring.x * std::cos(phi), ring.y, ring.x * std::sin(phi));
            mesh.vertices.push_back(
                Vertex{pos, n, glm::vec2(0.5f + 0.5f * std::cos(phi), 0.5f + 0.5f * std::sin(phi)), glm::vec4(0.0f)});
        }
        for (uint32_t j = 0; j < segments; ++j) push_facing(mesh, center, center + 1 + j, center + 2 + j, n);
    };
    if (cap_bottom) cap(profile.front(), -1.0f);
    if (cap_top) cap(profile.back(), 1.0f);
    return mesh;
}

Mesh make_cylinder(float radius, float height) {
    return make_lathe({{radius, 0.0f}, {radius, height}}, {{1.0f, 0.0f}, {1.0f, 0.0f}}, 64, true, true);
}

Mesh make_cone(float radius, float height) {
    const glm::vec2 n = glm::normalize(glm::vec2(height, radius));
    // The apex row has a tiny radius so that its normals stay those of the slope.
    return make_lathe({{radius, 0.0f}, {radius * 1e-4f, height}}, {n, n}, 64, true, false);
}

// A torus lying flat on the floor: ring radius `major`, tube radius `minor`.
Mesh make_torus(float major, float minor) {
    Mesh mesh;
    const uint32_t rings = 72, sides = 28;
    for (uint32_t i = 0; i <= rings; ++i) {
        const float phi = 2.0f * kPi * float(i) / float(rings);
        const glm::vec3 dir(std::cos(phi), 0.0f, std::sin(phi));
        for (uint32_t j = 0; j <= sides; ++j) {
            const float theta = 2.0f * kPi * float(j) / float(sides);
            const glm::vec3 n = std::cos(theta) * dir + glm::vec3(0.0f, std::sin(theta), 0.0f);
            const glm::vec3 pos = major * dir + minor * n + glm::vec3(0.0f, minor, 0.0f);
            mesh.vertices.push_back(
                Vertex{pos, n, glm::vec2(3.0f * float(i) / float(rings), float(j) / float(sides)), glm::vec4(0.0f)});
        }
    }
    auto at = [&](uint32_t i, uint32_t j) { return i * (sides + 1) + j; };
    for (uint32_t i = 0; i < rings; ++i) {
        for (uint32_t j = 0; j < sides; ++j) {
            const uint32_t a = at(i, j), b = at(i + 1, j), c = at(i + 1, j + 1), d = at(i, j + 1);
            const glm::vec3 out = mesh.vertices[a].normal + mesh.vertices[c].normal;
            push_facing(mesh, a, b, d, out);
            push_facing(mesh, b, c, d, out);
        }
    }
    return mesh;
}

// An icosphere of `subdivisions` levels standing on the floor; faceted (flat normals) or smooth.
Mesh make_icosphere(float radius, uint32_t subdivisions, bool faceted) {
    const float t = (1.0f + std::sqrt(5.0f)) * 0.5f;
    std::vector<glm::vec3> points = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                                     {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
    for (glm::vec3& p : points) p = glm::normalize(p);
    std::vector<glm::uvec3> faces = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                     {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                     {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                     {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
    for (uint32_t level = 0; level < subdivisions; ++level) {
        std::map<std::pair<uint32_t, uint32_t>, uint32_t> midpoints;
        auto mid = [&](uint32_t a, uint32_t b) {
            const auto key = std::minmax(a, b);
            auto it = midpoints.find(key);
            if (it != midpoints.end()) return it->second;
            points.push_back(glm::normalize(points[a] + points[b]));
            const auto index = uint32_t(points.size() - 1);
            midpoints.emplace(key, index);
            return index;
        };
        std::vector<glm::uvec3> next;
        for (const glm::uvec3& f : faces) {
            const uint32_t ab = mid(f.x, f.y), bc = mid(f.y, f.z), ca = mid(f.z, f.x);
            next.insert(next.end(), {{f.x, ab, ca}, {f.y, bc, ab}, {f.z, ca, bc}, {ab, bc, ca}});
        }
        faces = std::move(next);
    }
    Mesh mesh;
    const glm::vec3 lift(0.0f, radius, 0.0f);
    auto uv_of = [](const glm::vec3& d) {
        return glm::vec2(0.5f + std::atan2(d.z, d.x) / (2.0f * kPi), std::acos(std::clamp(d.y, -1.0f, 1.0f)) / kPi);
    };
    if (faceted) {
        for (const glm::uvec3& f : faces) {
            const glm::vec3 n = glm::normalize(points[f.x] + points[f.y] + points[f.z]);
            const auto base = uint32_t(mesh.vertices.size());
            for (uint32_t k : {f.x, f.y, f.z}) {
                mesh.vertices.push_back(Vertex{radius * points[k] + lift, n, uv_of(points[k]), glm::vec4(0.0f)});
            }
            push_facing(mesh, base, base + 1, base + 2, n);
        }
    } else {
        for (const glm::vec3& p : points)
            mesh.vertices.push_back(Vertex{radius * p + lift, p, uv_of(p), glm::vec4(0.0f)});
        for (const glm::uvec3& f : faces) push_facing(mesh, f.x, f.y, f.z, points[f.x] + points[f.y] + points[f.z]);
    }
    return mesh;
}

// A disc of `segments` triangles around `center` facing `normal` (an emitter emits towards it).
Mesh make_disc(const glm::vec3& center, const glm::vec3& normal, float radius, uint32_t segments) {
    Mesh mesh;
    const glm::vec3 helper = std::abs(normal.y) < 0.9f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0);
    const glm::vec3 u = glm::normalize(glm::cross(helper, normal));
    const glm::vec3 v = glm::cross(normal, u);
    mesh.vertices.push_back(Vertex{center, normal, glm::vec2(0.5f), glm::vec4(0.0f)});
    for (uint32_t j = 0; j <= segments; ++j) {
        const float phi = 2.0f * kPi * float(j) / float(segments);
        mesh.vertices.push_back(Vertex{center + radius * (std::cos(phi) * u + std::sin(phi) * v), normal,
                                       glm::vec2(0.5f + 0.5f * std::cos(phi), 0.5f + 0.5f * std::sin(phi)),
                                       glm::vec4(0.0f)});
    }
    for (uint32_t j = 0; j < segments; ++j) push_facing(mesh, 0, 1 + j, 2 + j, normal);
    return mesh;
}

// ---------------------------------------------------------------------------------------------
// Procedural textures, RGBA8 sRGB, 128 × 128, tiling.

constexpr uint32_t kTextureSize = 128;

uint8_t to_srgb8(float linear) {
    return uint8_t(
        std::lround(std::clamp(base::srgb_from_linear(std::clamp(linear, 0.0f, 1.0f)), 0.0f, 1.0f) * 255.0f));
}

// Lattice hash in [0, 1) (integer only), periodic with period `period`.
float lattice(int32_t x, int32_t y, int32_t period, uint32_t salt) {
    x = ((x % period) + period) % period;
    y = ((y % period) + period) % period;
    uint64_t s = (uint64_t(uint32_t(x)) << 32 | uint32_t(y)) ^ (uint64_t(salt) * 0x9e3779b97f4a7c15ull);
    return float(splitmix64(s) >> 40) * (1.0f / 16777216.0f);
}

float smooth(float t) {
    return t * t * t * (t * (t * 6.0f - 15.0f) + 10.0f);
}

// Value noise at (x, y) in lattice units, periodic in `period`.
float value_noise(float x, float y, int32_t period, uint32_t salt) {
    const auto xi = int32_t(std::floor(x)), yi = int32_t(std::floor(y));
    const float fx = smooth(x - float(xi)), fy = smooth(y - float(yi));
    const float a = lattice(xi, yi, period, salt), b = lattice(xi + 1, yi, period, salt);
    const float c = lattice(xi, yi + 1, period, salt), d = lattice(xi + 1, yi + 1, period, salt);
    return (a + (b - a) * fx) + ((c + (d - c) * fx) - (a + (b - a) * fx)) * fy;
}

// Perlin gradient noise in about [-1, 1], periodic in `period`.
float perlin_noise(float x, float y, int32_t period, uint32_t salt) {
    const auto xi = int32_t(std::floor(x)), yi = int32_t(std::floor(y));
    const float fx = x - float(xi), fy = y - float(yi);
    auto grad = [&](int32_t gx, int32_t gy, float dx, float dy) {
        const float angle = 2.0f * kPi * lattice(gx, gy, period, salt);
        return std::cos(angle) * dx + std::sin(angle) * dy;
    };
    const float a = grad(xi, yi, fx, fy), b = grad(xi + 1, yi, fx - 1.0f, fy);
    const float c = grad(xi, yi + 1, fx, fy - 1.0f), d = grad(xi + 1, yi + 1, fx - 1.0f, fy - 1.0f);
    const float u = smooth(fx), v = smooth(fy);
    return 1.41421356f * ((a + (b - a) * u) + ((c + (d - c) * u) - (a + (b - a) * u)) * v);
}

enum class Pattern { kChecker, kStripes, kValueNoise, kPerlinNoise };
constexpr std::array<const char*, 4> kPatternNames = {"checker", "stripes", "value noise", "Perlin noise"};

Texture make_pattern_texture(Pattern pattern, Rng& rng, const glm::vec3& a, const glm::vec3& b, std::string* what) {
    Texture tex;
    tex.width = tex.height = kTextureSize;
    tex.srgb = true;
    tex.rgba8.resize(size_t(kTextureSize) * kTextureSize * 4);
    const int32_t cells = rng.between(2, 8);
    const int32_t stripes = rng.between(2, 10);
    const bool diagonal = rng.chance(0.5f);
    const int32_t octaves = rng.between(2, 5);
    const auto salt = rng.next();
    const bool marble = rng.chance(0.5f);
    for (uint32_t y = 0; y < kTextureSize; ++y) {
        for (uint32_t x = 0; x < kTextureSize; ++x) {
            const float u = (float(x) + 0.5f) / float(kTextureSize), v = (float(y) + 0.5f) / float(kTextureSize);
            float t = 0.0f;
            switch (pattern) {
                case Pattern::kChecker:
                    t = float((int(u * float(cells)) + int(v * float(cells))) % 2);
                    break;
                case Pattern::kStripes: {
                    const float s = diagonal ? u + v : u;
                    t = std::fmod(s * float(stripes), 1.0f) < 0.5f ? 0.0f : 1.0f;
                    break;
                }
                case Pattern::kValueNoise: {
                    float sum = 0.0f, amplitude = 0.5f, norm = 0.0f;
                    for (int32_t o = 0; o < octaves; ++o) {
                        const int32_t period = 4 << o;
                        sum +=
                            amplitude * value_noise(u * float(period), v * float(period), period, salt + uint32_t(o));
                        norm += amplitude;
                        amplitude *= 0.5f;
                    }
                    t = sum / norm;
                    break;
                }
                case Pattern::kPerlinNoise: {
                    float sum = 0.0f, amplitude = 0.5f;
                    for (int32_t o = 0; o < octaves; ++o) {
                        const int32_t period = 4 << o;
                        sum +=
                            amplitude * perlin_noise(u * float(period), v * float(period), period, salt + uint32_t(o));
                        amplitude *= 0.5f;
                    }
                    t = marble ? 0.5f + 0.5f * std::sin(2.0f * kPi * (float(stripes) * u + 3.0f * sum))
                               : std::clamp(0.5f + sum, 0.0f, 1.0f);
                    break;
                }
            }
            const glm::vec3 c = a + (b - a) * t;
            uint8_t* p = &tex.rgba8[(size_t(y) * kTextureSize + x) * 4];
            p[0] = to_srgb8(c.r);
            p[1] = to_srgb8(c.g);
            p[2] = to_srgb8(c.b);
            p[3] = 255;
        }
    }
    const char* name = kPatternNames[size_t(pattern)];
    tex.name = name;
    switch (pattern) {
        case Pattern::kChecker:
            *what = fmt("%s %dx%d", name, cells, cells);
            break;
        case Pattern::kStripes:
            *what = fmt("%s x%d%s", name, stripes, diagonal ? " diagonal" : "");
            break;
        case Pattern::kValueNoise:
            *what = fmt("%s, %d octaves", name, octaves);
            break;
        case Pattern::kPerlinNoise:
            *what = fmt("%s, %d octaves%s", name, octaves, marble ? ", marble" : "");
            break;
    }
    *what += " " + vec_text(a) + "-" + vec_text(b);
    return tex;
}

// ---------------------------------------------------------------------------------------------
// Materials.

enum class Kind { kDiffuse, kPlastic, kRoughMetal, kSmoothMetal, kGlass, kEmissive, kCount };
constexpr std::array<const char*, 6> kKindNames = {"diffuse",      "plastic", "rough metal",
                                                   "smooth metal", "glass",   "emissive"};

struct Metal {
    const char* name;
    glm::vec3 f0;
};
constexpr std::array<Metal, 6> kMetals = {{{"gold", {1.0f, 0.766f, 0.336f}},
                                           {"copper", {0.955f, 0.638f, 0.538f}},
                                           {"silver", {0.972f, 0.960f, 0.915f}},
                                           {"aluminium", {0.913f, 0.922f, 0.924f}},
                                           {"iron", {0.562f, 0.565f, 0.578f}},
                                           {"brass", {0.910f, 0.778f, 0.423f}}}};

// ---------------------------------------------------------------------------------------------
// The generator.

struct Window {  // an opening in a wall or the ceiling, for the irradiance estimate
    std::array<glm::vec3, 4> corners;
    glm::vec3 normal;  // pointing into the room
};

struct AreaLight {
    std::array<glm::vec3, 4> corners;
    glm::vec3 normal;  // emitting side
    uint32_t material;
};

struct Placed {
    glm::vec2 xz;
    float footprint;
    float height;
    Kind kind;
    std::string label;
};

class Generator {
public:
    Generator(uint64_t seed, const RandomSceneOptions& options)
        : seed_(seed),
          options_(options),
          layout_rng_(seed, Stream::kLayout),
          object_rng_(seed, Stream::kObjects),
          material_rng_(seed, Stream::kMaterials),
          texture_rng_(seed, Stream::kTextures),
          light_rng_(seed, Stream::kLights),
          camera_rng_(seed, Stream::kCamera) {
        dirs_ = options.asset_dirs.empty() ? asset_search_path() : options.asset_dirs;
    }

    Result<RandomScene> run();

private:
    uint32_t add_material(Material m) {
        scene_.materials.push_back(std::move(m));
        return uint32_t(scene_.materials.size() - 1);
    }
    int32_t add_texture(Texture t) {
        if (scene_.textures.size() >= options_.max_textures) return -1;
        scene_.textures.push_back(std::move(t));
        return int32_t(scene_.textures.size() - 1);
    }
    void add_mesh(Mesh mesh, std::string name, uint32_t material) {
        mesh.name = std::move(name);
        mesh.material = material;
        scene_.meshes.push_back(std::move(mesh));
    }
    std::optional<std::filesystem::path> asset(std::string_view relative) const {
        if (!options_.use_assets) return std::nullopt;
        return find_asset(relative, dirs_);
    }

    // A textured or plain surface material of kind diffuse/plastic for floors and walls.
    uint32_t surface_material(const std::string& name, glm::vec3 albedo, bool allow_texture, float texture_chance,
                              std::string* what);
    uint32_t object_material(Kind kind, const std::string& name, bool closed, std::string* what);

    void build_open_ground();
    void build_room();
    Status place_objects();
    Status load_model(const std::filesystem::path& path, const Placed& spot, float yaw, bool override_material,
                      Kind kind, const std::string& label, std::string* what);
    Status build_environment();
    void build_lights();
    void build_camera();
    void normalise_lighting();

    float env_luminance(const glm::vec3& d) const;
    float irradiance_env(const glm::vec3& x, const glm::vec3& n) const;

    uint64_t seed_;
    const RandomSceneOptions& options_;
    std::vector<std::filesystem::path> dirs_;
    Rng layout_rng_, object_rng_, material_rng_, texture_rng_, light_rng_, camera_rng_;
    Scene scene_;
    std::vector<std::string> lines_;

    bool interior_ = false;
    glm::vec3 room_{0.0f};  // width (x), height (y), depth (z)
    std::vector<Window> windows_;
    float content_radius_ = 2.0f;
    std::vector<Placed> placed_;
    int32_t caustic_object_ = -1;     // index into placed_ of a glass (or smooth metal) object
    std::set<uint32_t> used_models_;  // indices into kModels
    glm::vec3 target_{0.0f};
    float last_surface_luminance_ = 0.3f;  // mean albedo of the last surface_material()
    float surface_luminance_ = 0.3f;       // of the floor (open) or 0.7 floor + 0.3 walls (interior)

    // Lights, with their unit irradiance at the estimate points.
    std::vector<AreaLight> area_lights_;
    std::vector<std::string> area_light_lines_;
    int32_t sun_material_ = -1;
    glm::vec3 sun_dir_{0.0f, 1.0f, 0.0f};
    float sun_solid_angle_ = 0.0f;
    float sun_share_ = 0.0f;
    std::vector<float> area_shares_;
    float env_share_ = 0.0f;
    std::vector<std::pair<uint32_t, float>> small_emitters_;    // material, irradiance target at the object
    std::vector<std::pair<uint32_t, float>> emissive_objects_;  // material, brightness over the target
    std::string env_line_;
    std::string sun_line_;
    std::vector<float> env_lum_;  // luminance of the map per texel
};

uint32_t Generator::surface_material(const std::string& name, glm::vec3 albedo, bool allow_texture,
                                     float texture_chance, std::string* what) {
    Rng& rng = material_rng_;
    Material m;
    m.name = name;
    m.base_color = albedo;
    const bool plastic = rng.chance(0.25f);
    m.specular = plastic ? 1.0f : 0.0f;
    m.roughness = plastic ? rng.range(0.15f, 0.6f) : 1.0f;
    const bool textured = rng.chance(texture_chance);
    const auto pattern = Pattern(rng.below(4));
    const glm::vec3 second = random_albedo(rng, 0.05f, 0.8f);
    *what = fmt("%s %s", plastic ? "plastic" : "diffuse", vec_text(albedo).c_str());
    if (plastic) *what += fmt(" roughness %.2f", double(m.roughness));
    last_surface_luminance_ = luminance(albedo);
    if (allow_texture && textured) {
        std::string tex_what;
        Texture tex = make_pattern_texture(pattern, texture_rng_, albedo, second, &tex_what);
        tex.name = name + " " + tex.name;
        const int32_t index = add_texture(std::move(tex));
        if (index >= 0) {
            m.base_color = glm::vec3(1.0f);
            m.base_color_texture = index;
            *what = fmt("%s, texture %s", plastic ? "plastic" : "diffuse", tex_what.c_str());
            last_surface_luminance_ = 0.5f * (luminance(albedo) + luminance(second));
        }
    }
    return add_material(std::move(m));
}

uint32_t Generator::object_material(Kind kind, const std::string& name, bool closed, std::string* what) {
    Rng& rng = material_rng_;
    Material m;
    m.name = name + " " + kKindNames[size_t(kind)];
    switch (kind) {
        case Kind::kDiffuse:
        case Kind::kPlastic: {
            const bool plastic = kind == Kind::kPlastic;
            m.base_color = random_albedo(rng);
            m.specular = plastic ? 1.0f : 0.0f;
            m.roughness = plastic ? rng.range(0.02f, 0.5f) : 1.0f;
            *what = fmt("%s %s", kKindNames[size_t(kind)], vec_text(m.base_color).c_str());
            if (plastic) *what += fmt(" roughness %.2f", double(m.roughness));
            const bool textured = rng.chance(0.35f);
            const auto pattern = Pattern(rng.below(4));
            const glm::vec3 second = random_albedo(rng);
            if (textured) {
                std::string tex_what;
                Texture tex = make_pattern_texture(pattern, texture_rng_, m.base_color, second, &tex_what);
                tex.name = name + " " + tex.name;
                const int32_t index = add_texture(std::move(tex));
                if (index >= 0) {
                    m.base_color = glm::vec3(1.0f);
                    m.base_color_texture = index;
                    *what = fmt("%s%s, texture %s", kKindNames[size_t(kind)],
                                plastic ? fmt(" roughness %.2f", double(m.roughness)).c_str() : "", tex_what.c_str());
                }
            }
            break;
        }
        case Kind::kRoughMetal:
        case Kind::kSmoothMetal: {
            const Metal& metal = kMetals[rng.below(uint32_t(kMetals.size()))];
            m.metallic = 1.0f;
            m.base_color = metal.f0;
            m.roughness = kind == Kind::kSmoothMetal ? rng.range(0.0f, 0.12f) : rng.range(0.3f, 0.7f);
            *what = fmt("%s %s roughness %.2f", kKindNames[size_t(kind)], metal.name, double(m.roughness));
            break;
        }
        case Kind::kGlass: {
            m.transmission = 1.0f;
            m.metallic = 0.0f;
            m.specular = 1.0f;
            m.ior = rng.range(1.3f, 1.8f);
            const bool rough = rng.chance(0.35f);
            m.roughness = rough ? rng.range(0.08f, 0.35f) : 0.0f;
            const bool volume = closed && rng.chance(0.6f);
            m.thin_walled = !volume;
            const glm::vec3 tint = hsv(rng.uniform(), rng.range(0.05f, 0.6f), 1.0f);
            const float distance = rng.range(0.15f, 2.0f);
            m.base_color = glm::vec3(1.0f);
            *what = fmt("glass ior %.2f, %s, ", double(m.ior),
                        rough ? fmt("rough %.2f", double(m.roughness)).c_str() : "smooth");
            if (volume) {
                m.attenuation_color = tint;
                m.attenuation_distance = distance;
                *what += fmt("volumetric, attenuation %s over %.2f m", vec_text(tint).c_str(), double(distance));
            } else {
                *what += "thin-walled";
            }
            break;
        }
        case Kind::kEmissive:
        case Kind::kCount: {
            m.base_color = glm::vec3(0.05f);
            m.roughness = 1.0f;
            m.specular = 0.0f;
            const glm::vec3 c = rng.chance(0.5f) ? light_color(rng) : hsv(rng.uniform(), rng.range(0.5f, 1.0f), 1.0f);
            m.emission = c / std::max(luminance(c), 1e-3f);  // scaled by normalise_lighting()
            const float brightness = rng.range(1.5f, 5.0f);
            *what = fmt("emissive %s, %.1fx a white diffuse surface", vec_text(m.emission).c_str(), double(brightness));
            const uint32_t index = add_material(std::move(m));
            emissive_objects_.emplace_back(index, brightness);
            return index;
        }
    }
    return add_material(std::move(m));
}

void Generator::build_open_ground() {
    const float half = 40.0f;
    std::string what;
    const uint32_t material = surface_material("ground", random_albedo(material_rng_, 0.2f, 0.6f), true, 0.6f, &what);
    Mesh ground;
    add_quad(
        ground,
        {glm::vec3(-half, 0, -half), glm::vec3(half, 0, -half), glm::vec3(half, 0, half), glm::vec3(-half, 0, half)},
        glm::vec3(0, 10, 0), glm::vec2(2.0f * half / 2.0f));
    add_mesh(std::move(ground), "ground", material);
    surface_luminance_ = last_surface_luminance_;
    content_radius_ = layout_rng_.range(1.0f, 2.0f);
    lines_.push_back(fmt("layout: open ground plane %.0f x %.0f m, content within %.1f m of the origin",
                         double(2 * half), double(2 * half), double(content_radius_)));
    lines_.push_back("ground: " + what);
}

void Generator::build_room() {
    Rng& rng = layout_rng_;
    const float w = rng.range(5.0f, 9.0f), h = rng.range(2.6f, 3.6f), d = rng.range(5.0f, 9.0f);
    room_ = {w, h, d};
    const glm::vec3 center(0.0f, 0.5f * h, 0.0f);
    std::string floor_what, wall_what, ceiling_what;
    const uint32_t floor =
        surface_material("floor", random_albedo(material_rng_, 0.15f, 0.6f), true, 0.7f, &floor_what);
    const float floor_luminance = last_surface_luminance_;
    const uint32_t wall = surface_material("walls", random_albedo(material_rng_, 0.45f, 0.85f), true, 0.2f, &wall_what);
    surface_luminance_ = 0.7f * floor_luminance + 0.3f * last_surface_luminance_;  // the floor fills more of the view
    const uint32_t ceiling = surface_material("ceiling", glm::vec3(rng.range(0.6f, 0.85f)), false, 0.0f, &ceiling_what);
    const float x0 = -0.5f * w, x1 = 0.5f * w, z0 = -0.5f * d, z1 = 0.5f * d;
    Mesh floor_mesh;
    add_quad(floor_mesh, {glm::vec3(x0, 0, z0), glm::vec3(x1, 0, z0), glm::vec3(x1, 0, z1), glm::vec3(x0, 0, z1)},
             center, glm::vec2(w, d) * 0.5f);
    add_mesh(std::move(floor_mesh), "floor", floor);

    // Walls: 0 = -z, 1 = +x, 2 = +z, 3 = -x; each runs from `start` along `along` for `length`.
    struct WallSpec {
        glm::vec3 start, along;
        float length;
    };
    const std::array<WallSpec, 4> walls = {{{glm::vec3(x0, 0, z0), glm::vec3(1, 0, 0), w},
                                            {glm::vec3(x1, 0, z0), glm::vec3(0, 0, 1), d},
                                            {glm::vec3(x1, 0, z1), glm::vec3(-1, 0, 0), w},
                                            {glm::vec3(x0, 0, z1), glm::vec3(0, 0, -1), d}}};
    const uint32_t window_wall = rng.below(4);
    const bool second_wall = rng.chance(0.35f);
    const uint32_t other_wall = (window_wall + 1 + 2 * rng.below(2)) % 4;  // a neighbour
    int window_count = 0;
    Mesh wall_mesh;
    for (uint32_t wi = 0; wi < 4; ++wi) {
        const WallSpec& spec = walls[wi];
        auto at = [&](float u, float v) { return spec.start + u * spec.along + glm::vec3(0, v, 0); };
        auto quad = [&](float u0, float u1, float v0, float v1) {
            if (u1 - u0 <= 1e-4f || v1 - v0 <= 1e-4f) return;
            add_quad(wall_mesh, {at(u0, v0), at(u1, v0), at(u1, v1), at(u0, v1)}, center,
                     glm::vec2(u1 - u0, v1 - v0) * 0.5f);
        };
        const bool has_windows = wi == window_wall || (second_wall && wi == other_wall);
        const int count = has_windows ? rng.between(1, 3) : 0;
        // Windows: equal slots along the wall, each with a random width within its slot.
        float u = 0.0f;
        const float slot = spec.length / float(std::max(count, 1));
        const float sill = rng.range(0.5f, 1.0f);
        const float top = std::min(h - 0.3f, sill + rng.range(0.9f, 1.8f));
        for (int k = 0; k < count; ++k) {
            const float width = std::min(slot - 0.4f, rng.range(0.8f, 2.0f));
            const float u0 = float(k) * slot + 0.5f * (slot - width), u1 = u0 + width;
            quad(u, u0, 0.0f, h);
            quad(u0, u1, 0.0f, sill);
            quad(u0, u1, top, h);
            u = u1;
            const glm::vec3 inward = center - at(0.5f * (u0 + u1), 0.5f * h);
            glm::vec3 n = glm::cross(glm::vec3(0, 1, 0), spec.along);
            if (glm::dot(n, inward) < 0.0f) n = -n;
            windows_.push_back(Window{{at(u0, sill), at(u1, sill), at(u1, top), at(u0, top)}, n});
            ++window_count;
        }
        quad(u, spec.length, 0.0f, h);
    }
    add_mesh(std::move(wall_mesh), "walls", wall);

    // Ceiling, with a skylight hole sometimes.
    Mesh ceiling_mesh;
    const bool skylight = rng.chance(0.3f);
    auto cquad = [&](float a0, float a1, float b0, float b1) {
        if (a1 - a0 <= 1e-4f || b1 - b0 <= 1e-4f) return;
        add_quad(ceiling_mesh, {glm::vec3(a0, h, b0), glm::vec3(a1, h, b0), glm::vec3(a1, h, b1), glm::vec3(a0, h, b1)},
                 center, glm::vec2(a1 - a0, b1 - b0) * 0.5f);
    };
    const float sw = rng.range(0.8f, 1.6f), sd = rng.range(0.8f, 1.6f);
    const float sx = rng.range(x0 + 0.5f, x1 - 0.5f - sw), sz = rng.range(z0 + 0.5f, z1 - 0.5f - sd);
    if (skylight) {
        cquad(x0, sx, z0, z1);
        cquad(sx + sw, x1, z0, z1);
        cquad(sx, sx + sw, z0, sz);
        cquad(sx, sx + sw, sz + sd, z1);
        windows_.push_back(Window{{glm::vec3(sx, h, sz), glm::vec3(sx + sw, h, sz), glm::vec3(sx + sw, h, sz + sd),
                                   glm::vec3(sx, h, sz + sd)},
                                  glm::vec3(0, -1, 0)});
    } else {
        cquad(x0, x1, z0, z1);
    }
    add_mesh(std::move(ceiling_mesh), "ceiling", ceiling);
    content_radius_ = std::max(0.8f, 0.5f * std::min(w, d) - 1.4f);
    content_radius_ = std::min(content_radius_, rng.range(1.0f, 2.0f));
    lines_.push_back(
        fmt("layout: interior room %.1f x %.1f x %.1f m (w x h x d), %d window(s)%s, content within "
            "%.1f m of the centre",
            double(w), double(h), double(d), window_count, skylight ? " and a skylight" : "", double(content_radius_)));
    lines_.push_back("floor: " + floor_what);
    lines_.push_back("walls: " + wall_what + "; ceiling: " + ceiling_what);
}

// Models: the CC0 ones (their own material is a plain grey: always replaced) and assimp's glTF 2.0
// samples (their materials kept half of the time).
struct ModelSpec {
    const char* relative;
    bool cc0;
    bool closed;
};
constexpr std::array<ModelSpec, 6> kModels = {
    {{"models/bunny.glb", true, true},
     {"models/suzi.glb", true, false},
     {"2CylinderEngine-glTF-Binary/2CylinderEngine.glb", false, false},
     {"BoxTextured-glTF-Binary/BoxTextured.glb", false, true},
     {"glTF-Sample-Models/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf", false, true},
     {"ClearCoat-glTF/ClearCoatTest.gltf", false, false}}};

Status Generator::load_model(const std::filesystem::path& path, const Placed& spot, float yaw, bool override_material,
                             Kind kind, const std::string& label, std::string* what) {
    auto model = load_gltf(path);
    if (!model) return model.error();
    Aabb box;
    for (const Mesh& mesh : model->meshes) {
        for (const Vertex& v : mesh.vertices) box.extend(v.position);
    }
    if (box.empty()) return make_error(ErrorCode::kFormatError, path.string() + ": the model has no geometry");
    const glm::vec3 e = box.extent();
    const float scale = spot.height / std::max({e.x, e.y, e.z, 1e-6f});
    const glm::mat4 m = glm::translate(glm::mat4(1.0f), glm::vec3(spot.xz.x, 0.0f, spot.xz.y)) *
                        glm::rotate(glm::mat4(1.0f), yaw, glm::vec3(0, 1, 0)) *
                        glm::scale(glm::mat4(1.0f), glm::vec3(scale)) *
                        glm::translate(glm::mat4(1.0f), -glm::vec3(box.center().x, box.min.y, box.center().z));
    std::string material_what;
    uint32_t material = 0;
    if (override_material) {
        material = object_material(kind, label, false, &material_what);
    }
    const auto material_base = uint32_t(scene_.materials.size());
    const auto texture_base = int32_t(scene_.textures.size());
    const bool textures_fit = scene_.textures.size() + model->textures.size() <= options_.max_textures;
    if (!override_material) {
        for (Material mat : model->materials) {
            for (int32_t* t : {&mat.base_color_texture, &mat.metallic_roughness_texture, &mat.normal_texture,
                               &mat.emissive_texture, &mat.transmission_texture}) {
                if (*t >= 0) *t = textures_fit ? *t + texture_base : -1;
            }
            add_material(std::move(mat));
        }
        if (textures_fit) {
            for (Texture& t : model->textures) scene_.textures.push_back(std::move(t));
        }
        material_what = fmt("its own %zu material(s)%s", model->materials.size(),
                            model->textures.empty() ? ""
                            : textures_fit          ? fmt(" and %zu texture(s)", model->textures.size()).c_str()
                                                    : " (textures dropped: over the texture budget)");
    }
    size_t triangles = 0;
    for (Mesh& mesh : model->meshes) {
        transform_mesh(mesh, m);
        mesh.material = override_material ? material : mesh.material + material_base;
        mesh.name = label + " " + mesh.name;
        mesh.analytic_sphere = -1;
        triangles += mesh.triangle_count();
        scene_.meshes.push_back(std::move(mesh));
    }
    *what = fmt("model %s (%zu triangles), %.2f m, yaw %.0f deg, %s", path.filename().string().c_str(), triangles,
                double(spot.height), double(yaw * 180.0f / kPi), material_what.c_str());
    return {};
}

Status Generator::place_objects() {
    Rng& rng = object_rng_;
    const int32_t count = rng.between(3, 7);
    // Shapes: sphere, box, torus, cylinder, cone, icosphere, CC0 model, glTF sample model.
    constexpr std::array<float, 8> kShapeWeights = {0.22f, 0.14f, 0.1f, 0.1f, 0.06f, 0.1f, 0.16f, 0.12f};
    constexpr std::array<float, 6> kKindWeights = {0.2f, 0.2f, 0.13f, 0.13f, 0.24f, 0.1f};
    bool has_caustic_caster = false;
    for (int32_t i = 0; i < count; ++i) {
        const size_t shape = rng.pick(kShapeWeights);
        auto kind = Kind(rng.pick(kKindWeights));
        // The last object is glass when nothing so far casts caustics.
        if (i == count - 1 && !has_caustic_caster) kind = Kind::kGlass;
        const float size = rng.range(0.4f, 1.2f);
        const float yaw = rng.range(0.0f, 2.0f * kPi);
        const float aspect = rng.range(0.5f, 1.6f);
        const uint32_t model_pick = rng.below(shape == 6 ? 2u : 4u);
        const bool keep_model_material = rng.chance(0.5f);
        const bool faceted = rng.chance(0.5f);
        const uint32_t subdivisions = uint32_t(rng.between(1, 3));
        // Position: rejection sampling of a free spot in the content disc.
        float footprint = 0.5f * size;
        if (shape == 1) footprint = 0.5f * size * std::sqrt(1.0f + aspect * aspect) * 0.75f;
        if (shape == 2) footprint = 0.5f * size;
        Placed spot{glm::vec2(0.0f), footprint, size, kind, fmt("object %d", i + 1)};
        bool found = false;
        for (int attempt = 0; attempt < 64 && !found; ++attempt) {
            const float r = content_radius_ * std::sqrt(rng.uniform());
            const float a = rng.range(0.0f, 2.0f * kPi);
            spot.xz = glm::vec2(r * std::cos(a), r * std::sin(a));
            found = true;
            for (const Placed& other : placed_) {
                if (glm::length(spot.xz - other.xz) < spot.footprint + other.footprint + 0.1f) found = false;
            }
        }
        if (!found) continue;
        const glm::mat4 place = glm::translate(glm::mat4(1.0f), glm::vec3(spot.xz.x, 0.0f, spot.xz.y)) *
                                glm::rotate(glm::mat4(1.0f), yaw, glm::vec3(0, 1, 0));
        std::string shape_what, material_what;
        const std::string label = spot.label;
        // Analytic spheres are not next-event-estimation emitters: an emissive "sphere" is an
        // icosphere instead.
        if (shape == 0 && kind != Kind::kEmissive) {
            const float r = 0.5f * size;
            const uint32_t material = object_material(kind, label, true, &material_what);
            const Sphere sphere{glm::vec3(spot.xz.x, r, spot.xz.y), r, material};
            scene_.spheres.push_back(sphere);
            Mesh stand_in = tessellate_sphere(sphere, int32_t(scene_.spheres.size() - 1), 32);
            stand_in.name = label + " sphere";
            scene_.meshes.push_back(std::move(stand_in));
            shape_what = fmt("analytic sphere r %.2f m", double(r));
        } else if (shape == 6 || shape == 7) {
            // A model already placed gives way to the next one of its group.
            uint32_t pick = model_pick;
            const uint32_t group = shape == 6 ? 2u : 4u;
            for (uint32_t k = 0; k < group && used_models_.count(pick + (shape == 6 ? 0u : 2u)) != 0; ++k) {
                pick = (pick + 1) % group;
            }
            const uint32_t model_index = pick + (shape == 6 ? 0u : 2u);
            used_models_.insert(model_index);
            const ModelSpec& spec = kModels[model_index];
            const auto path =
                spec.cc0 ? asset(spec.relative)
                         : (options_.use_assets && std::filesystem::exists(options_.gltf_samples_dir / spec.relative)
                                ? std::optional(options_.gltf_samples_dir / spec.relative)
                                : std::nullopt);
            if (path) {
                const bool override_material = spec.cc0 || !keep_model_material;
                if (kind == Kind::kGlass && !override_material) kind = Kind::kPlastic;  // its own materials
                spot.kind = override_material ? kind : Kind::kDiffuse;
                HIMALAYA_TRY(load_model(*path, spot, yaw, override_material, kind, label, &shape_what));
                lines_.push_back(fmt("%s: %s at (%.2f, %.2f)", label.c_str(), shape_what.c_str(), double(spot.xz.x),
                                     double(spot.xz.y)));
                if (override_material && (kind == Kind::kGlass || kind == Kind::kSmoothMetal)) {
                    has_caustic_caster = true;
                    if (caustic_object_ < 0 || kind == Kind::kGlass) caustic_object_ = int32_t(placed_.size());
                }
                placed_.push_back(spot);
                continue;
            }
            // No such file: a smooth icosphere instead, described as such.
            const uint32_t material = object_material(kind, label, true, &material_what);
            Mesh mesh = make_icosphere(0.5f * size, 3, false);
            transform_mesh(mesh, place);
            add_mesh(std::move(mesh), label + " icosphere", material);
            shape_what = fmt("icosphere r %.2f m (stand-in: %s not found)", double(0.5f * size), spec.relative);
        } else {
            Mesh mesh;
            bool closed = true;
            switch (shape) {
                case 1:
                    mesh = make_box(glm::vec3(size, size * aspect * 0.8f, size * 0.75f));
                    spot.height = size * aspect * 0.8f;
                    shape_what = fmt("box %.2f x %.2f x %.2f m, yaw %.0f deg", double(size), double(spot.height),
                                     double(size * 0.75f), double(yaw * 180.0f / kPi));
                    break;
                case 2: {
                    const float minor = 0.5f * size * rng.range(0.15f, 0.35f);
                    mesh = make_torus(0.5f * size - minor, minor);
                    spot.height = 2.0f * minor;
                    shape_what = fmt("torus R %.2f r %.2f m", double(0.5f * size - minor), double(minor));
                    break;
                }
                case 3:
                    mesh = make_cylinder(0.35f * size, size * aspect);
                    spot.height = size * aspect;
                    shape_what = fmt("cylinder r %.2f h %.2f m", double(0.35f * size), double(spot.height));
                    break;
                case 4:
                    mesh = make_cone(0.45f * size, size * aspect);
                    spot.height = size * aspect;
                    shape_what = fmt("cone r %.2f h %.2f m", double(0.45f * size), double(spot.height));
                    break;
                default: {
                    const uint32_t levels = shape == 0 ? 3 : subdivisions;
                    const bool flat = shape != 0 && faceted;
                    mesh = make_icosphere(0.5f * size, levels, flat);
                    shape_what = fmt("icosphere r %.2f m, %u subdivision(s), %s", double(0.5f * size), levels,
                                     flat ? "faceted" : "smooth");
                    break;
                }
            }
            const uint32_t material = object_material(kind, label, closed, &material_what);
            transform_mesh(mesh, place);
            add_mesh(std::move(mesh), label, material);
        }
        if (kind == Kind::kGlass || kind == Kind::kSmoothMetal) {
            has_caustic_caster = true;
            if (caustic_object_ < 0 || kind == Kind::kGlass) caustic_object_ = int32_t(placed_.size());
        }
        lines_.push_back(fmt("%s: %s at (%.2f, %.2f), %s", label.c_str(), shape_what.c_str(), double(spot.xz.x),
                             double(spot.xz.y), material_what.c_str()));
        placed_.push_back(spot);
    }
    return {};
}

constexpr std::array<const char*, 18> kHdris = {"apartment", "bridge",  "city",   "dawn",   "esplanade", "forest",
                                                "hall",      "lab",     "lobby",  "night",  "park",      "sky",
                                                "studio",    "sunrise", "sunset", "venice", "warehouse", "workshop"};

// The HDRIs of @pmndrs/assets are lossy-compressed for the web: each holds a few hundred to a few
// thousand negative texels (ringing around the sun, down to -3894 next to 29856 in esplanade.exr);
// load_environment_map() clamps them to 0 and counts them for the description.
Status Generator::build_environment() {
    Rng& rng = light_rng_;
    const bool want_map = rng.chance(interior_ ? 0.85f : 0.9f);
    const std::vector<std::filesystem::path>& files = options_.hdri_files;
    const uint32_t pick = rng.below(uint32_t(files.empty() ? kHdris.size() : files.size()));
    const std::string hdri = files.empty() ? std::string(kHdris[pick]) + ".exr" : files[pick].filename().string();
    const float rotation = std::floor(rng.range(0.0f, 360.0f));
    const glm::vec3 sky = hsv(rng.range(0.55f, 0.65f), rng.range(0.1f, 0.5f), 1.0f);
    if (want_map) {
        const auto path = files.empty() ? asset("hdri/" + hdri) : std::optional(files[pick]);
        if (path) {
            size_t clamped = 0;
            auto map = load_environment_map(path->string(), &clamped);
            if (!map) return map.error();
            scene_.environment.map = std::move(*map);
            scene_.environment.rotation_degrees = rotation;
            scene_.environment.intensity = 1.0f;
            const EnvironmentMap& m = *scene_.environment.map;
            env_lum_.resize(size_t(m.width) * m.height);
            for (size_t i = 0; i < env_lum_.size(); ++i) {
                env_lum_[i] = luminance(glm::vec3(m.rgb[i * 3], m.rgb[i * 3 + 1], m.rgb[i * 3 + 2]));
            }
            env_line_ =
                fmt("environment: HDRI %s (%s%ux%u, %zu negative texel values clamped to 0), "
                    "rotation %.0f deg",
                    hdri.c_str(), files.empty() ? "CC0, " : "", m.width, m.height, clamped, double(rotation));
            return {};
        }
    }
    scene_.environment.radiance = sky / luminance(sky);
    env_line_ = fmt("environment: uniform sky %s%s", vec_text(scene_.environment.radiance).c_str(),
                    want_map ? fmt(" (HDRI %s not found)", hdri.c_str()).c_str() : "");
    return {};
}

float Generator::env_luminance(const glm::vec3& d) const {
    const Environment& env = scene_.environment;
    if (!env.map) return luminance(env.radiance) * env.intensity;
    // Undo the rotation (map(R_y(-rotation) d)), then look up the lat-long texel.
    const float a = -glm::radians(env.rotation_degrees);
    const glm::vec3 r(std::cos(a) * d.x + std::sin(a) * d.z, d.y, -std::sin(a) * d.x + std::cos(a) * d.z);
    const float theta = std::acos(std::clamp(r.y, -1.0f, 1.0f));
    float phi = std::atan2(r.z, r.x);
    if (phi < 0.0f) phi += 2.0f * kPi;
    const EnvironmentMap& m = *env.map;
    const auto x = std::min(uint32_t(phi / (2.0f * kPi) * float(m.width)), m.width - 1);
    const auto y = std::min(uint32_t(theta / kPi * float(m.height)), m.height - 1);
    return env_lum_[size_t(y) * m.width + x] * env.intensity;
}

// Luminance irradiance at `x` (normal `n`) from the environment: the upper hemisphere for open
// scenes (the ground hides the rest), through the windows for interiors.
float Generator::irradiance_env(const glm::vec3& x, const glm::vec3& n) const {
    double sum = 0.0;
    if (!interior_) {
        const uint32_t w = 128, h = 64;  // a coarse quadrature is plenty for an estimate
        for (uint32_t j = 0; j < h / 2; ++j) {
            const float theta = kPi * (float(j) + 0.5f) / float(h);
            for (uint32_t i = 0; i < w; ++i) {
                const float phi = 2.0f * kPi * (float(i) + 0.5f) / float(w);
                const glm::vec3 d(std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi));
                const float c = glm::dot(d, n);
                if (c <= 0.0f) continue;
                // Average the map over the cell (it is finer than the quadrature).
                sum += double(env_luminance(d) * c * std::sin(theta)) * (2.0 * kPi / w) * (kPi / h);
            }
        }
        return float(sum);
    }
    for (const Window& win : windows_) {
        const glm::vec3 e0 = win.corners[1] - win.corners[0], e1 = win.corners[3] - win.corners[0];
        const float area = glm::length(glm::cross(e0, e1));
        const int k = 6;
        for (int a = 0; a < k; ++a) {
            for (int b = 0; b < k; ++b) {
                const glm::vec3 p = win.corners[0] + e0 * ((float(a) + 0.5f) / k) + e1 * ((float(b) + 0.5f) / k);
                const glm::vec3 v = p - x;
                const float r2 = glm::dot(v, v);
                const glm::vec3 d = v / std::sqrt(r2);
                const float cn = glm::dot(d, n), cw = -glm::dot(d, win.normal);
                if (cn <= 0.0f || cw <= 0.0f) continue;
                sum += double(env_luminance(d) * cn * cw / r2) * double(area) / (k * k);
            }
        }
    }
    return float(sum);
}

void Generator::build_lights() {
    Rng& rng = light_rng_;
    // Sun: a small bright disc far away.
    const bool sun = rng.chance(interior_ ? 0.55f : 0.75f);
    const float elevation = glm::radians(rng.range(interior_ ? 20.0f : 12.0f, interior_ ? 50.0f : 70.0f));
    float azimuth = rng.range(0.0f, 2.0f * kPi);
    const float angular_radius = glm::radians(rng.range(2.0f, 5.0f));
    const glm::vec3 sun_color = light_color(rng);
    if (interior_ && !windows_.empty()) {
        // Shine in through a window: from outside, opposite its inward normal.
        const Window& win = windows_[rng.below(uint32_t(windows_.size()))];
        if (win.normal.y > -0.5f) azimuth = std::atan2(-win.normal.z, -win.normal.x) + rng.range(-0.5f, 0.5f);
    }
    sun_share_ = rng.range(0.4f, 1.2f);
    if (sun) {
        sun_dir_ = glm::vec3(std::cos(elevation) * std::cos(azimuth), std::sin(elevation),
                             std::cos(elevation) * std::sin(azimuth));
        const float distance = 500.0f;
        const float radius = distance * std::tan(angular_radius);
        sun_solid_angle_ = kPi * radius * radius / (distance * distance);
        Material m;
        m.name = "sun";
        m.base_color = glm::vec3(0.0f);
        m.specular = 0.0f;
        m.emission = sun_color;
        sun_material_ = int32_t(add_material(std::move(m)));
        add_mesh(make_disc(distance * sun_dir_, -sun_dir_, radius, 24), "sun", uint32_t(sun_material_));
        sun_line_ = fmt("sun: elevation %.0f deg, azimuth %.0f deg, angular radius %.1f deg, colour %s",
                        double(glm::degrees(elevation)), double(glm::degrees(azimuth)),
                        double(glm::degrees(angular_radius)), vec_text(sun_color).c_str());
        scene_.light.direction = sun_dir_;
        scene_.light.color = sun_color;
    }
    env_share_ = rng.range(0.25f, 1.0f);

    // Area lights: ceiling panels inside, hovering panels outside.
    const int32_t count = interior_ ? rng.between(1, 3) : (rng.chance(0.45f) ? rng.between(1, 2) : 0);
    for (int32_t i = 0; i < count; ++i) {
        const float w = rng.range(0.4f, 1.4f), d = rng.range(0.3f, 1.0f);
        const glm::vec3 color = light_color(rng);
        const float share = rng.range(0.3f, 1.0f);
        glm::vec3 center, normal, u, v;
        if (interior_) {
            center = glm::vec3(rng.range(-0.5f * room_.x + 0.8f, 0.5f * room_.x - 0.8f), room_.y - 0.01f,
                               rng.range(-0.5f * room_.z + 0.8f, 0.5f * room_.z - 0.8f));
            normal = glm::vec3(0, -1, 0);
            u = glm::vec3(0.5f * w, 0, 0);
            v = glm::vec3(0, 0, 0.5f * d);
        } else {
            const float a = rng.range(0.0f, 2.0f * kPi), el = glm::radians(rng.range(25.0f, 70.0f));
            const float dist = rng.range(2.5f, 4.5f);
            center = dist * glm::vec3(std::cos(el) * std::cos(a), std::sin(el), std::cos(el) * std::sin(a)) +
                     glm::vec3(0, 0.4f, 0);
            normal = glm::normalize(glm::vec3(0, 0.4f, 0) - center);
            const glm::vec3 side = glm::normalize(glm::cross(normal, glm::vec3(0, 1, 0)));
            u = 0.5f * w * side;
            v = 0.5f * d * glm::cross(side, normal);
        }
        Material m;
        m.name = fmt("area light %d", i + 1);
        m.base_color = glm::vec3(0.1f);
        m.specular = 0.0f;
        m.emission = color;
        const uint32_t material = add_material(std::move(m));
        const std::array<glm::vec3, 4> corners = {center - u - v, center + u - v, center + u + v, center - u + v};
        Mesh mesh;
        add_quad(mesh, corners, center + normal);
        add_mesh(std::move(mesh), fmt("area light %d", i + 1), material);
        area_lights_.push_back(AreaLight{corners, normal, material});
        area_shares_.push_back(share);
        area_light_lines_.push_back(fmt("area light %d: %.2f x %.2f m at %s facing %s, colour %s", i + 1, double(w),
                                        double(d), vec_text(center).c_str(), vec_text(normal).c_str(),
                                        vec_text(color).c_str()));
    }

    // Small bright emitters: next to the glass (caustics), sometimes one more anywhere (fireflies).
    const int32_t smalls = (caustic_object_ >= 0 && rng.chance(0.8f) ? 1 : 0) + (rng.chance(0.3f) ? 1 : 0);
    for (int32_t i = 0; i < smalls; ++i) {
        const bool near_caustic = i == 0 && caustic_object_ >= 0;
        const Placed& anchor = near_caustic ? placed_[size_t(caustic_object_)]
                                            : placed_[rng.below(uint32_t(std::max<size_t>(placed_.size(), 1)))];
        const float radius = rng.range(0.05f, 0.12f);
        const float a = rng.range(0.0f, 2.0f * kPi);
        const float gap = anchor.footprint + rng.range(0.15f, 0.5f);
        const glm::vec3 pos(anchor.xz.x + gap * std::cos(a), std::max(anchor.height * rng.range(0.6f, 1.6f), 0.15f),
                            anchor.xz.y + gap * std::sin(a));
        const glm::vec3 color = light_color(rng);
        const float strength = rng.range(1.0f, 4.0f);  // irradiance at the anchor over the target
        Material m;
        m.name = fmt("small emitter %d", i + 1);
        m.base_color = glm::vec3(0.0f);
        m.specular = 0.0f;
        m.emission = color;
        const uint32_t material = add_material(std::move(m));
        Mesh mesh = make_icosphere(radius, 1, false);
        transform_mesh(mesh, glm::translate(glm::mat4(1.0f), pos - glm::vec3(0, radius, 0)));
        add_mesh(std::move(mesh), fmt("small emitter %d", i + 1), material);
        // Irradiance of a sphere of radiance L, radius r at distance D: pi L r^2 / D^2.
        const float dist =
            std::max(glm::length(pos - glm::vec3(anchor.xz.x, 0.5f * anchor.height, anchor.xz.y)), radius * 2.0f);
        small_emitters_.emplace_back(material, strength / (kPi * radius * radius / (dist * dist)));
        area_light_lines_.push_back(
            fmt("small emitter %d: sphere r %.3f m at %s next to %s, colour %s, %.1fx the "
                "target irradiance there",
                i + 1, double(radius), vec_text(pos).c_str(), anchor.label.c_str(), vec_text(color).c_str(),
                double(strength)));
    }
}

void Generator::build_camera() {
    Rng& rng = camera_rng_;
    Aabb content;
    for (const Placed& p : placed_) {
        content.extend(glm::vec3(p.xz.x - p.footprint, 0.0f, p.xz.y - p.footprint));
        content.extend(glm::vec3(p.xz.x + p.footprint, p.height, p.xz.y + p.footprint));
    }
    if (content.empty()) {
        content.extend(glm::vec3(-0.5f, 0.0f, -0.5f));
        content.extend(glm::vec3(0.5f));
    }
    const float fov = rng.range(35.0f, 60.0f);
    const float azimuth = rng.range(0.0f, 2.0f * kPi);
    const float elevation = glm::radians(rng.range(interior_ ? 8.0f : 10.0f, interior_ ? 30.0f : 38.0f));
    const float zoom = rng.range(0.75f, 1.05f);
    target_ = content.center();
    target_.y = std::min(target_.y, 0.6f * content.max.y);
    const float radius = 0.5f * glm::length(glm::vec3(content.extent().x, content.extent().y, content.extent().z));
    const float half = glm::radians(0.5f * fov);
    float distance = zoom * std::max(radius, 0.5f) / std::sin(half);
    const glm::vec3 dir(std::cos(elevation) * std::cos(azimuth), std::sin(elevation),
                        std::cos(elevation) * std::sin(azimuth));
    float fov_used = fov;
    if (interior_) {
        // Stay inside the room (25 cm from the walls); widen the lens when that cuts the distance.
        float limit = distance;
        const glm::vec3 lo(-0.5f * room_.x + 0.25f, 0.2f, -0.5f * room_.z + 0.25f);
        const glm::vec3 hi(0.5f * room_.x - 0.25f, room_.y - 0.25f, 0.5f * room_.z - 0.25f);
        for (int axis = 0; axis < 3; ++axis) {
            if (dir[axis] > 1e-6f) limit = std::min(limit, (hi[axis] - target_[axis]) / dir[axis]);
            if (dir[axis] < -1e-6f) limit = std::min(limit, (lo[axis] - target_[axis]) / dir[axis]);
        }
        if (limit < distance) {
            fov_used = std::min(85.0f, glm::degrees(2.0f * std::asin(std::min(1.0f, radius / std::max(limit, 0.1f)))));
            fov_used = std::max(fov_used, fov);
            distance = std::max(limit, 0.3f);
        }
    }
    Camera& cam = scene_.camera;
    cam.position = target_ + distance * dir;
    cam.target = target_;
    cam.up = glm::vec3(0, 1, 0);
    cam.vertical_fov_degrees = fov_used;
    cam.near_plane = 0.02f;
    cam.far_plane = 2000.0f;
    lines_.push_back(fmt("camera: position %s looking at %s, vertical fov %.0f deg", vec_text(cam.position).c_str(),
                         vec_text(cam.target).c_str(), double(fov_used)));
}

// Scales every light so that the estimated direct irradiance at the content centre (the mean of an
// up-facing and a camera-facing surface) is the seed's target, split among the lights by their
// drawn shares. Occlusion by the objects is ignored; for interiors the sun (which may or may not
// reach the centre through a window) is set relative to the target instead, and the environment
// is seen through the windows.
void Generator::normalise_lighting() {
    Rng& rng = light_rng_;
    const float ev = rng.range(-0.5f, 0.5f);
    // Brighter light on dark surroundings, dimmer on bright ones (half the difference, in log).
    const float surroundings = std::clamp(std::sqrt(0.3f / std::max(surface_luminance_, 0.01f)), 0.7f, 1.6f);
    const float target = (interior_ ? 1.15f : 2.0f) * surroundings * std::exp2(ev);
    const glm::vec3 x = target_;
    glm::vec3 to_cam = scene_.camera.position - x;
    to_cam.y = 0.0f;
    const glm::vec3 n_cam = glm::length(to_cam) > 1e-4f ? glm::normalize(to_cam) : glm::vec3(1, 0, 0);
    const std::array<glm::vec3, 2> normals = {glm::vec3(0, 1, 0), n_cam};
    auto mean2 = [&](auto&& f) { return 0.5f * (f(normals[0]) + f(normals[1])); };

    // Unit contributions (luminance irradiance per unit radiance / intensity).
    const float e_env = mean2([&](const glm::vec3& n) { return irradiance_env(x, n); });
    const float e_sun =
        interior_ ? 0.0f
                  : mean2([&](const glm::vec3& n) { return sun_solid_angle_ * std::max(0.0f, glm::dot(n, sun_dir_)); });
    std::vector<float> e_area;
    for (const AreaLight& l : area_lights_) {
        e_area.push_back(mean2([&](const glm::vec3& n) {
            const glm::vec3 e0 = l.corners[1] - l.corners[0], e1 = l.corners[3] - l.corners[0];
            const float area = glm::length(glm::cross(e0, e1));
            double sum = 0.0;
            const int k = 4;
            for (int a = 0; a < k; ++a) {
                for (int b = 0; b < k; ++b) {
                    const glm::vec3 p = l.corners[0] + e0 * ((float(a) + 0.5f) / k) + e1 * ((float(b) + 0.5f) / k);
                    const glm::vec3 v = p - x;
                    const float r2 = std::max(glm::dot(v, v), 1e-4f);
                    const glm::vec3 d = v / std::sqrt(r2);
                    sum += double(std::max(0.0f, glm::dot(d, n)) * std::max(0.0f, -glm::dot(d, l.normal)) / r2);
                }
            }
            return float(sum) * area / float(k * k);
        }));
    }

    // Shares among the lights that reach the centre; the environment is capped so that its sky is
    // never brighter than 3x the target as seen from open ground.
    float total_share = env_share_;
    if (e_sun > 0.0f) total_share += sun_share_;
    for (size_t i = 0; i < e_area.size(); ++i) {
        if (e_area[i] > 0.0f) total_share += area_shares_[i];
    }
    const bool has_map = bool(scene_.environment.map);
    float env_scale = 1.0f;
    if (e_env > 0.0f) {
        env_scale = target * env_share_ / total_share / e_env;
        const float open_sky = kPi * (has_map ? 1.0f : luminance(scene_.environment.radiance));
        float map_mean = 1.0f;
        if (has_map) {
            double s = 0.0;
            for (float v : env_lum_) s += v;
            map_mean = float(s / double(env_lum_.size()));
        }
        env_scale = std::min(env_scale, 3.0f * target / (open_sky * map_mean));
    }
    const float env_part = env_scale * e_env;
    float rest_share = total_share - env_share_;
    const float rest_target = std::max(target - env_part, 0.0f);
    if (rest_share <= 0.0f && env_part < 0.5f * target) {
        // Nothing but a dim environment: let it supply the whole target after all.
        env_scale = e_env > 0.0f ? target / e_env : env_scale;
    }
    if (has_map) {
        scene_.environment.intensity = env_scale;
        // Renderers that ignore the map (the raster ambient, a path tracer without map support) light
        // with `radiance`: the map's mean radiance.
        const EnvironmentMap& m = *scene_.environment.map;
        glm::dvec3 mean(0.0);
        for (size_t i = 0; i < m.rgb.size(); i += 3) mean += glm::dvec3(m.rgb[i], m.rgb[i + 1], m.rgb[i + 2]);
        const size_t texels = m.rgb.size() / 3;
        scene_.environment.radiance = glm::vec3(mean / double(texels)) * env_scale;
    } else {
        scene_.environment.radiance *= env_scale;
    }
    const float per_share = rest_share > 0.0f ? rest_target / rest_share : 0.0f;
    std::string sun_part;
    if (sun_material_ >= 0) {
        Material& sun = scene_.materials[size_t(sun_material_)];
        // Interior: as bright as an outdoor sun giving 2x the target; open: its share.
        const float want = interior_ ? 2.0f * target : per_share * sun_share_;
        const float radiance = want / std::max(interior_ ? sun_solid_angle_ : e_sun, 1e-9f);
        sun.emission *= radiance;
        // The raster path's light is unshadowed: inside, only a hint of the sun through the windows.
        scene_.light.intensity = interior_ ? 0.3f * target : sun_solid_angle_ * radiance;
        sun_part = fmt(", sun %.2f", double(interior_ ? 0.0f : want));
    } else {
        scene_.light.direction = glm::normalize(glm::vec3(0.3f, 1.0f, 0.2f));
        scene_.light.intensity = 0.5f * target;
    }
    std::string area_part;
    for (size_t i = 0; i < area_lights_.size(); ++i) {
        const float want = e_area[i] > 0.0f ? per_share * area_shares_[i] : 0.0f;
        const float radiance = e_area[i] > 0.0f ? want / e_area[i] : target;
        scene_.materials[area_lights_[i].material].emission *= radiance;
        area_part += fmt(", area %zu %.2f", i + 1, double(want));
    }
    for (const auto& [material, scale] : small_emitters_) {
        scene_.materials[material].emission *= scale * target;
    }
    for (const auto& [material, brightness] : emissive_objects_) {
        scene_.materials[material].emission *= brightness * target / kPi;
    }

    if (!env_line_.empty()) {
        lines_.push_back(env_line_ + fmt(", %s %.3g", has_map ? "intensity" : "radiance scale", double(env_scale)));
    }
    if (!sun_line_.empty()) lines_.push_back(sun_line_);
    if (sun_material_ < 0) lines_.push_back("sun: none");
    for (const std::string& line : area_light_lines_) lines_.push_back(line);
    if (area_lights_.empty()) lines_.push_back("area lights: none");
    lines_.push_back(
        fmt("lighting: target direct irradiance %.2f at %s (EV %+.1f, surroundings x%.2f); estimated "
            "shares: environment %.2f%s%s%s",
            double(target), vec_text(x).c_str(), double(ev), double(surroundings), double(env_scale * e_env),
            sun_part.c_str(), area_part.c_str(),
            interior_ && sun_material_ >= 0 ? " (interior sun: 2x the target outdoors, not counted)" : ""));
}

Result<RandomScene> Generator::run() {
    scene_.name = fmt("random:%llu", static_cast<unsigned long long>(seed_));
    lines_.push_back(fmt("scene random:%llu", static_cast<unsigned long long>(seed_)));
    interior_ = layout_rng_.chance(0.45f);
    if (interior_) {
        build_room();
    } else {
        build_open_ground();
    }
    HIMALAYA_TRY(place_objects());
    HIMALAYA_TRY(build_environment());
    build_lights();
    build_camera();
    normalise_lighting();
    lines_.push_back(fmt("totals: %zu meshes, %zu analytic spheres, %zu materials, %zu procedural/model textures",
                         scene_.meshes.size(), scene_.spheres.size(), scene_.materials.size(), scene_.textures.size()));
    scene_.update_derived();
    HIMALAYA_TRY(scene_.validate());
    return RandomScene{std::move(scene_), std::move(lines_)};
}

}  // namespace

std::vector<std::filesystem::path> asset_search_path() {
    std::vector<std::filesystem::path> dirs;
    if (const char* env = std::getenv("HIMALAYA_ASSETS")) {
        std::string_view rest(env);
        while (!rest.empty()) {
            const size_t colon = rest.find(':');
            const std::string_view entry = rest.substr(0, colon);
            if (!entry.empty()) dirs.emplace_back(std::string(entry));
            if (colon == std::string_view::npos) break;
            rest.remove_prefix(colon + 1);
        }
    }
    const std::string_view baked = HIMALAYA_ASSETS_DIR;
    if (!baked.empty()) dirs.emplace_back(std::string(baked));
    return dirs;
}

std::optional<std::filesystem::path> find_asset(std::string_view relative,
                                                const std::vector<std::filesystem::path>& dirs) {
    const std::vector<std::filesystem::path> search = dirs.empty() ? asset_search_path() : dirs;
    for (const std::filesystem::path& dir : search) {
        std::error_code ec;
        const std::filesystem::path candidate = dir / std::string(relative);
        if (std::filesystem::is_regular_file(candidate, ec)) return candidate;
    }
    return std::nullopt;
}

Result<RandomScene> generate_random_scene(uint64_t seed, const RandomSceneOptions& options) {
    Generator generator(seed, options);
    return generator.run();
}

Result<Scene> make_random_scene(uint64_t seed, const RandomSceneOptions& options) {
    auto generated = generate_random_scene(seed, options);
    if (!generated) return generated.error();
    return std::move(generated->scene);
}

Result<std::optional<uint64_t>> parse_random_scene_name(std::string_view name) {
    constexpr std::string_view kPrefix = "random:";
    if (!name.starts_with(kPrefix)) return std::optional<uint64_t>();
    const std::string_view digits = name.substr(kPrefix.size());
    uint64_t seed = 0;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), seed);
    const bool all_digits =
        !digits.empty() && std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; });
    if (!all_digits || ec != std::errc() || end != digits.data() + digits.size()) {
        return make_error(ErrorCode::kInvalidArgument,
                          "bad random scene '" + std::string(name) +
                              "': expected random:SEED with SEED a decimal integer in 0..18446744073709551615");
    }
    return std::optional<uint64_t>(seed);
}

}  // namespace himalaya::scene
