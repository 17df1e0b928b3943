#include <himalaya/scene/gltf_loader.h>

#include <himalaya/base/input_policy.h>

#include <spdlog/spdlog.h>

#include <glm/gtc/matrix_inverse.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>

// stb_image with internal linkage: another translation unit may carry its own copy.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#define STBI_NO_STDIO
#include <stb_image.h>
#pragma GCC diagnostic pop

// tinygltf parses JSON and resolves buffers; images are decoded here (never by tinygltf, which
// would read image buffer views without bounds checks), external images are read here too.
#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#include <tiny_gltf.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace himalaya::scene {

namespace {

namespace fs = std::filesystem;

bool finite(const glm::vec3& v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

// tinygltf's messages as one printable line (a parse error may quote raw bytes of the file).
std::string one_line(std::string s) {
    while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
    for (char& c : s) {
        const auto u = static_cast<unsigned char>(c);
        if (c == '\n')
            c = ';';
        else if (u < 0x20 || u >= 0x7f)
            c = '?';
    }
    return s;
}

std::string percent_decode(const std::string& s) {
    std::string out;
    for (size_t i = 0; i < s.size(); ++i) {
        if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
            std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
            out += char(std::stoi(s.substr(i + 1, 2), nullptr, 16));
            i += 2;
        } else {
            out += s[i];
        }
    }
    return out;
}

// tinygltf calls this for every image it finds. Bytes of data-URI images are kept to decode
// later; buffer-view images are left alone: their view is validated before decoding.
bool keep_encoded_image(tinygltf::Image* image, const int, std::string*, std::string*, int, int,
                        const unsigned char* bytes, int size, void*) {
    if (image->bufferView >= 0) return true;
    if (bytes != nullptr && size > 0) image->image.assign(bytes, bytes + size);
    image->as_is = true;
    return true;
}

// A regular file of at most the policy's max_file_bytes, read at its real size (a FIFO or
// /dev/zero is refused before it is opened).
Result<std::vector<unsigned char>> read_file(const fs::path& path, const std::string& label) {
    std::error_code ec;
    if (!fs::exists(path, ec)) {
        return make_error(ErrorCode::kNotFound, label + ": no such file");
    }
    if (fs::is_directory(path, ec)) {
        return make_error(ErrorCode::kIoError, label + ": is a directory, not a file");
    }
    auto size = base::check_input_file(path, base::input_policy().max_file_bytes);
    if (!size) return make_error(size.error().code, label + ": " + size.error().message);
    std::ifstream in(path, std::ios::binary);
    if (!in) return make_error(ErrorCode::kIoError, label + ": cannot open for reading");
    std::vector<unsigned char> bytes(*size);
    in.read(reinterpret_cast<char*>(bytes.data()), std::streamsize(bytes.size()));
    if (in.bad() || uint64_t(in.gcount()) != *size) return make_error(ErrorCode::kIoError, label + ": read error");
    return bytes;
}

// tinygltf's file callbacks: buffers are read through read_file (regular files within the size
// limit) and only from inside the scene's folder unless the policy allows more.
struct GltfFiles {
    fs::path folder;
    base::InputPolicy policy;
};

bool gltf_file_exists(const std::string& path, void*) {
    std::error_code ec;
    return fs::exists(path, ec);
}

std::string gltf_expand_path(const std::string& path, void*) {
    return path;
}

bool gltf_read_whole_file(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
    const auto* files = static_cast<const GltfFiles*>(user);
    if (Status inside = base::check_inside_folder(path, files->folder, path, files->policy); !inside) {
        if (err) *err += "File read error: " + inside.error().message + "\n";
        return false;
    }
    auto bytes = read_file(path, base::printable(path));
    if (!bytes) {
        if (err) *err += "File read error: " + bytes.error().message + "\n";
        return false;
    }
    *out = std::move(*bytes);
    return true;
}

bool gltf_write_whole_file(std::string*, const std::string&, const std::vector<unsigned char>&, void*) {
    return false;  // the loader never writes
}

// tinygltf reads unsigned properties it cannot parse (a negative byteOffset) as absent, i.e. 0:
// refuse them before it does. `json` is the file's JSON text.
Status check_unsigned_properties(const std::string& json, const std::string& label) {
    const nlohmann::json doc = nlohmann::json::parse(json, nullptr, false);
    if (doc.is_discarded() || !doc.is_object()) return {};  // tinygltf reports the parse error
    static constexpr const char* kArrays[] = {"accessors", "bufferViews", "buffers"};
    static constexpr const char* kKeys[] = {"byteOffset", "byteLength", "byteStride", "count"};
    for (const char* array : kArrays) {
        const auto it = doc.find(array);
        if (it == doc.end() || !it->is_array()) continue;
        for (size_t i = 0; i < it->size(); ++i) {
            const nlohmann::json& object = (*it)[i];
            if (!object.is_object()) continue;
            for (const char* key : kKeys) {
                const auto value = object.find(key);
                if (value != object.end() && !value->is_number_unsigned()) {
                    return make_error(ErrorCode::kFormatError, label + ": " + array + "[" + std::to_string(i) + "]." +
                                                                   key + " is " + base::printable(value->dump()) +
                                                                   ", not an integer >= 0");
                }
            }
        }
    }
    return {};
}

const char* mode_name(int mode) {
    switch (mode) {
        case TINYGLTF_MODE_POINTS:
            return "POINTS";
        case TINYGLTF_MODE_LINE:
            return "LINES";
        case TINYGLTF_MODE_LINE_LOOP:
            return "LINE_LOOP";
        case TINYGLTF_MODE_LINE_STRIP:
            return "LINE_STRIP";
        default:
            return "unknown";
    }
}

// A checked window onto an accessor's elements. `data` is null for an accessor without a
// buffer view (all zeros, glTF 2.0 §5.1.1).
struct AccessorView {
    const unsigned char* data = nullptr;
    size_t count = 0;
    size_t stride = 0;
    int component_type = 0;
    int components = 0;
    bool normalized = false;

    [[nodiscard]] float component(size_t element, int c) const {
        if (data == nullptr) return 0.0f;
        const unsigned char* p = data + element * stride;
        switch (component_type) {
            case TINYGLTF_COMPONENT_TYPE_FLOAT: {
                float f;
                std::memcpy(&f, p + size_t(4) * c, 4);
                return f;
            }
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: {
                const float f = float(p[c]);
                return normalized ? f / 255.0f : f;
            }
            case TINYGLTF_COMPONENT_TYPE_BYTE: {
                const float f = float(int8_t(p[c]));
                return normalized ? std::max(f / 127.0f, -1.0f) : f;
            }
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
                uint16_t v;
                std::memcpy(&v, p + size_t(2) * c, 2);
                return normalized ? float(v) / 65535.0f : float(v);
            }
            case TINYGLTF_COMPONENT_TYPE_SHORT: {
                int16_t v;
                std::memcpy(&v, p + size_t(2) * c, 2);
                return normalized ? std::max(float(v) / 32767.0f, -1.0f) : float(v);
            }
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
                uint32_t v;
                std::memcpy(&v, p + size_t(4) * c, 4);
                return float(v);
            }
            default:
                return 0.0f;
        }
    }
    [[nodiscard]] uint32_t index(size_t element) const {
        if (data == nullptr) return 0;
        const unsigned char* p = data + element * stride;
        switch (component_type) {
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
                return p[0];
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
                uint16_t v;
                std::memcpy(&v, p, 2);
                return v;
            }
            default: {
                uint32_t v;
                std::memcpy(&v, p, 4);
                return v;
            }
        }
    }
};

struct DecodedImage {
    uint32_t width = 0;
    uint32_t height = 0;
    std::vector<uint8_t> rgba8;
};

// Positions, attributes and triangles of one primitive, in world space.
struct PrimitiveData {
    std::vector<glm::vec3> positions;
    std::vector<glm::vec3> normals;
    std::vector<glm::vec2> uvs;
    std::vector<glm::vec4> tangents;
    std::vector<uint32_t> indices;
};

class GltfReader {
public:
    explicit GltfReader(fs::path path) : path_(std::move(path)), label_(path_.string()) {}

    Result<Scene> read() {
        HIMALAYA_TRY(parse());
        HIMALAYA_TRY(check_required_extensions());
        HIMALAYA_TRY(read_materials());
        HIMALAYA_TRY(walk_nodes());
        if (meshes_.empty()) return fail(ErrorCode::kFormatError, "the scene has no triangle meshes");

        for (auto& [material, mesh] : meshes_) scene_.meshes.push_back(std::move(mesh));
        scene_.name = path_.stem().string();
        scene_.environment.radiance = glm::vec3(1.0f);
        scene_.update_derived();
        if (!have_camera_)
            frame_camera();
        else
            fit_camera_planes();
        if (!have_light_) {
            scene_.light.direction = glm::normalize(glm::vec3(0.3f, 1.0f, 0.5f));
            scene_.light.color = glm::vec3(1.0f);
            scene_.light.intensity = 3.0f;
        }
        if (Status s = scene_.validate(); !s) return fail(s.error().code, s.error().message);
        return std::move(scene_);
    }

private:
    Error fail(ErrorCode code, const std::string& what) const { return make_error(code, label_ + ": " + what); }

    Status parse() {
        auto bytes = read_file(path_, label_);
        if (!bytes) return bytes.error();
        if (bytes->size() > size_t(std::numeric_limits<unsigned int>::max())) {
            return fail(ErrorCode::kUnsupported, "files over 4 GiB are not supported");
        }
        tinygltf::TinyGLTF loader;
        loader.SetImageLoader(&keep_encoded_image, nullptr);
        files_.folder = path_.parent_path();
        files_.policy = policy_;
        loader.SetFsCallbacks(
            {&gltf_file_exists, &gltf_expand_path, &gltf_read_whole_file, &gltf_write_whole_file, &files_});
        std::string err;
        std::string warn;
        const std::string base_dir = path_.parent_path().string();
        const bool binary = bytes->size() >= 4 && std::memcmp(bytes->data(), "glTF", 4) == 0;
        // The JSON text: all of a .gltf, the first chunk of a .glb (header 12 bytes, chunk header 8).
        std::string json;
        if (!binary) {
            json.assign(reinterpret_cast<const char*>(bytes->data()), bytes->size());
        } else if (bytes->size() >= 20) {
            uint32_t length = 0;
            std::memcpy(&length, bytes->data() + 12, 4);
            if (length <= bytes->size() - 20) json.assign(reinterpret_cast<const char*>(bytes->data()) + 20, length);
        }
        HIMALAYA_TRY(check_unsigned_properties(json, label_));
        bool ok = false;
        try {
            if (binary) {
                ok = loader.LoadBinaryFromMemory(&model_, &err, &warn, bytes->data(),
                                                 static_cast<unsigned int>(bytes->size()), base_dir);
            } else {
                ok = loader.LoadASCIIFromString(&model_, &err, &warn, reinterpret_cast<const char*>(bytes->data()),
                                                static_cast<unsigned int>(bytes->size()), base_dir);
            }
        } catch (const std::exception& e) {
            err = e.what();
            ok = false;
        }
        if (!ok) {
            if (err.empty()) err = "parse error";
            if (err.find("outside the scene's folder") != std::string::npos) {
                return fail(ErrorCode::kInvalidArgument, "a buffer it refers to " + one_line(err));
            }
            const bool missing_file = err.find("File not found") != std::string::npos ||
                                      err.find("File read error") != std::string::npos ||
                                      err.find("File size mismatch") != std::string::npos;
            if (missing_file) {
                return fail(ErrorCode::kNotFound, "a buffer it refers to cannot be loaded: " + one_line(err));
            }
            return fail(ErrorCode::kFormatError, std::string(binary ? "not a valid glTF 2.0 binary (.glb) file: "
                                                                    : "not a valid glTF 2.0 file: ") +
                                                     one_line(err));
        }
        if (!warn.empty()) spdlog::warn("{}: {}", label_, one_line(warn));
        if (model_.asset.version.rfind("2.", 0) != 0) {
            return fail(ErrorCode::kFormatError,
                        "glTF version '" + model_.asset.version + "' is not supported (need 2.x)");
        }
        return {};
    }

    Status check_required_extensions() const {
        static constexpr const char* kSupported[] = {
            "KHR_materials_emissive_strength", "KHR_lights_punctual",  "KHR_mesh_quantization",
            "KHR_materials_transmission",      "KHR_materials_ior",    "KHR_materials_volume",
            "KHR_materials_specular",          "KHR_texture_transform"};
        for (const std::string& ext : model_.extensionsRequired) {
            if (std::find(std::begin(kSupported), std::end(kSupported), ext) == std::end(kSupported)) {
                return fail(ErrorCode::kUnsupported, "requires extension " + ext + ", which is not supported");
            }
        }
        return {};
    }

    // ---- accessors --------------------------------------------------------------------------

    Result<AccessorView> view_accessor(int index, const std::string& what, std::initializer_list<int> types) const {
        if (index < 0 || size_t(index) >= model_.accessors.size()) {
            return fail(ErrorCode::kFormatError, what + " refers to accessor " + std::to_string(index) +
                                                     ", but the file has " + std::to_string(model_.accessors.size()) +
                                                     " accessors");
        }
        const tinygltf::Accessor& acc = model_.accessors[size_t(index)];
        const std::string name = what + " (accessor " + std::to_string(index) + ")";
        if (acc.sparse.isSparse) {
            return fail(ErrorCode::kUnsupported, name + " is a sparse accessor, which is not supported");
        }
        if (std::find(types.begin(), types.end(), acc.type) == types.end()) {
            return fail(ErrorCode::kFormatError, name + " has the wrong element type");
        }
        const int component_size = tinygltf::GetComponentSizeInBytes(uint32_t(acc.componentType));
        const int components = tinygltf::GetNumComponentsInType(uint32_t(acc.type));
        if (component_size <= 0 || components <= 0 || acc.componentType == TINYGLTF_COMPONENT_TYPE_DOUBLE) {
            return fail(ErrorCode::kFormatError,
                        name + " has an invalid component type " + std::to_string(acc.componentType));
        }
        if (acc.count > policy_.max_accessor_count) {
            return fail(ErrorCode::kFormatError,
                        name + " has " + std::to_string(acc.count) + " elements, more than the limit of " +
                            std::to_string(policy_.max_accessor_count) + " (HIMALAYA_MAX_ACCESSOR_COUNT)");
        }
        AccessorView view;
        view.count = acc.count;
        view.component_type = acc.componentType;
        view.components = components;
        view.normalized = acc.normalized;
        const size_t element_size = size_t(component_size) * size_t(components);
        if (acc.bufferView < 0) return view;  // all zeros

        if (size_t(acc.bufferView) >= model_.bufferViews.size()) {
            return fail(ErrorCode::kFormatError, name + " refers to buffer view " + std::to_string(acc.bufferView) +
                                                     ", but the file has " + std::to_string(model_.bufferViews.size()));
        }
        const tinygltf::BufferView& bv = model_.bufferViews[size_t(acc.bufferView)];
        const std::string bv_name = "buffer view " + std::to_string(acc.bufferView);
        if (bv.buffer < 0 || size_t(bv.buffer) >= model_.buffers.size()) {
            return fail(ErrorCode::kFormatError, bv_name + " refers to buffer " + std::to_string(bv.buffer) +
                                                     ", but the file has " + std::to_string(model_.buffers.size()));
        }
        const tinygltf::Buffer& buffer = model_.buffers[size_t(bv.buffer)];
        if (bv.byteLength > buffer.data.size() || bv.byteOffset > buffer.data.size() - bv.byteLength) {
            return fail(ErrorCode::kFormatError, bv_name + " (bytes " + std::to_string(bv.byteOffset) + " + " +
                                                     std::to_string(bv.byteLength) + ") runs past the end of buffer " +
                                                     std::to_string(bv.buffer) + " (" +
                                                     std::to_string(buffer.data.size()) + " bytes" +
                                                     (buffer.data.empty() ? ", missing or empty" : "") + ")");
        }
        view.stride = bv.byteStride != 0 ? bv.byteStride : element_size;
        if (view.stride < element_size) {
            return fail(ErrorCode::kFormatError, bv_name + " has byteStride " + std::to_string(bv.byteStride) +
                                                     ", smaller than the " + std::to_string(element_size) +
                                                     "-byte elements of " + name);
        }
        if (acc.count > 0) {
            const bool fits = acc.byteOffset <= bv.byteLength && acc.count <= bv.byteLength &&
                              (acc.count - 1) * view.stride + element_size <= bv.byteLength - acc.byteOffset;
            if (!fits) {
                return fail(ErrorCode::kFormatError, name + ": " + std::to_string(acc.count) + " elements at offset " +
                                                         std::to_string(acc.byteOffset) + " run past the end of " +
                                                         bv_name + " (" + std::to_string(bv.byteLength) + " bytes)");
            }
        }
        view.data = buffer.data.data() + bv.byteOffset + acc.byteOffset;
        return view;
    }

    // Reads an attribute accessor into `out` (N float components per element).
    template <int N, typename Vec>
    Status read_floats(int index, const std::string& what, int type, std::vector<Vec>& out) const {
        auto view = view_accessor(index, what, {type});
        if (!view) return view.error();
        out.resize(view->count);
        for (size_t i = 0; i < view->count; ++i) {
            for (int c = 0; c < N; ++c) {
                const float f = view->component(i, c);
                if (!std::isfinite(f)) {
                    return fail(ErrorCode::kFormatError, what + " (accessor " + std::to_string(index) + ") element " +
                                                             std::to_string(i) + " is not finite");
                }
                out[i][c] = f;
            }
        }
        return {};
    }

    // ---- images, textures, materials -------------------------------------------------------

    Result<const DecodedImage*> image(int index) {
        if (auto it = images_.find(index); it != images_.end()) return &it->second;
        if (index < 0 || size_t(index) >= model_.images.size()) {
            return fail(ErrorCode::kFormatError, "refers to image " + std::to_string(index) + ", but the file has " +
                                                     std::to_string(model_.images.size()) + " images");
        }
        const tinygltf::Image& img = model_.images[size_t(index)];
        const std::string name =
            "image " + std::to_string(index) +
            (img.uri.empty() || img.uri.rfind("data:", 0) == 0 ? std::string()
                                                               : " ('" + base::printable(img.uri) + "')");
        const unsigned char* bytes = nullptr;
        size_t size = 0;
        std::vector<unsigned char> file_bytes;
        if (img.bufferView >= 0) {
            if (size_t(img.bufferView) >= model_.bufferViews.size()) {
                return fail(ErrorCode::kFormatError, name + " refers to buffer view " + std::to_string(img.bufferView) +
                                                         ", but the file has " +
                                                         std::to_string(model_.bufferViews.size()));
            }
            const tinygltf::BufferView& bv = model_.bufferViews[size_t(img.bufferView)];
            if (bv.buffer < 0 || size_t(bv.buffer) >= model_.buffers.size() ||
                bv.byteLength > model_.buffers[size_t(bv.buffer)].data.size() ||
                bv.byteOffset > model_.buffers[size_t(bv.buffer)].data.size() - bv.byteLength) {
                return fail(ErrorCode::kFormatError,
                            name + ": buffer view " + std::to_string(img.bufferView) + " lies outside its buffer");
            }
            bytes = model_.buffers[size_t(bv.buffer)].data.data() + bv.byteOffset;
            size = bv.byteLength;
        } else if (!img.image.empty()) {
            bytes = img.image.data();
            size = img.image.size();
        } else if (!img.uri.empty()) {
            const fs::path file = path_.parent_path() / fs::path(percent_decode(img.uri));
            if (Status inside = base::check_inside_folder(file, path_.parent_path(), img.uri, policy_); !inside) {
                return fail(inside.error().code, name + " cannot be read: " + inside.error().message);
            }
            auto read = read_file(file, base::printable(file.string()));
            if (!read) return fail(read.error().code, name + " cannot be read: " + read.error().message);
            file_bytes = std::move(*read);
            bytes = file_bytes.data();
            size = file_bytes.size();
        }
        if (bytes == nullptr || size == 0) return fail(ErrorCode::kFormatError, name + " has no data");
        if (size > size_t(std::numeric_limits<int>::max())) {
            return fail(ErrorCode::kUnsupported, name + " is larger than 2 GiB");
        }
        int w = 0;
        int h = 0;
        int channels = 0;
        // The header's size against the policy before stb allocates the pixels.
        if (stbi_info_from_memory(bytes, int(size), &w, &h, &channels) != 0) {
            if (Status st = base::check_image_size(uint64_t(std::max(w, 0)), uint64_t(std::max(h, 0)), size, policy_);
                !st) {
                return fail(ErrorCode::kFormatError, name + " cannot be decoded: " + st.error().message);
            }
        }
        stbi_uc* pixels = stbi_load_from_memory(bytes, int(size), &w, &h, &channels, 4);
        if (pixels == nullptr) {
            const char* reason = stbi_failure_reason();
            const std::string why = reason != nullptr && *reason != '\0' ? base::printable(reason)
                                                                         : "not a PNG or JPEG image stb_image can read";
            return fail(ErrorCode::kFormatError, name + " cannot be decoded: " + why);
        }
        DecodedImage decoded;
        decoded.width = uint32_t(w);
        decoded.height = uint32_t(h);
        decoded.rgba8.assign(pixels, pixels + size_t(w) * size_t(h) * 4);
        stbi_image_free(pixels);
        return &images_.emplace(index, std::move(decoded)).first->second;
    }

    static TextureWrap wrap(int mode) {
        switch (mode) {
            case TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE:
                return TextureWrap::kClampToEdge;
            case TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT:
                return TextureWrap::kMirroredRepeat;
            default:
                return TextureWrap::kRepeat;
        }
    }

    // Scene texture index for glTF texture `index` used as colour (srgb) or data; -1 for none.
    Result<int32_t> texture(int index, bool srgb, const std::string& what) {
        if (index < 0) return int32_t(-1);
        if (auto it = textures_.find({index, srgb}); it != textures_.end()) return it->second;
        if (size_t(index) >= model_.textures.size()) {
            return fail(ErrorCode::kFormatError, what + " refers to texture " + std::to_string(index) +
                                                     ", but the file has " + std::to_string(model_.textures.size()) +
                                                     " textures");
        }
        const tinygltf::Texture& tex = model_.textures[size_t(index)];
        if (tex.source < 0) {
            spdlog::warn("{}: texture {} has no image Himalaya can read; ignored", label_, index);
            return int32_t(-1);
        }
        auto img = image(tex.source);
        if (!img) {
            return make_error(img.error().code, img.error().message + " (used by " + what + ")");
        }
        Texture out;
        out.name = tex.name.empty() ? model_.images[size_t(tex.source)].name : tex.name;
        out.width = (*img)->width;
        out.height = (*img)->height;
        out.rgba8 = (*img)->rgba8;
        out.srgb = srgb;
        if (tex.sampler >= 0) {
            if (size_t(tex.sampler) >= model_.samplers.size()) {
                return fail(ErrorCode::kFormatError, "texture " + std::to_string(index) + " refers to sampler " +
                                                         std::to_string(tex.sampler) + ", but the file has " +
                                                         std::to_string(model_.samplers.size()));
            }
            const tinygltf::Sampler& s = model_.samplers[size_t(tex.sampler)];
            out.wrap_u = wrap(s.wrapS);
            out.wrap_v = wrap(s.wrapT);
            out.nearest = s.magFilter == TINYGLTF_TEXTURE_FILTER_NEAREST;
        }
        const auto scene_index = int32_t(scene_.textures.size());
        scene_.textures.push_back(std::move(out));
        textures_.emplace(std::make_pair(index, srgb), scene_index);
        return scene_index;
    }

    // ---- material extensions ----------------------------------------------------------------

    // The object of extension `name` in `extensions`, or nullptr.
    static const tinygltf::Value* extension(const tinygltf::ExtensionMap& extensions, const char* name) {
        const auto it = extensions.find(name);
        return it != extensions.end() && it->second.IsObject() ? &it->second : nullptr;
    }

    // Number `key` of `object` (default when absent); a present non-number or non-finite value fails.
    Result<float> number(const tinygltf::Value* object, const char* key, float fallback,
                         const std::string& what) const {
        if (object == nullptr || !object->Has(key)) return fallback;
        const tinygltf::Value& v = object->Get(key);
        if (!v.IsNumber() || !std::isfinite(v.GetNumberAsDouble())) {
            return fail(ErrorCode::kFormatError, what + ": '" + key + "' is not a finite number");
        }
        return float(v.GetNumberAsDouble());
    }

    Result<glm::vec3> vec3_of(const tinygltf::Value* object, const char* key, glm::vec3 fallback,
                              const std::string& what) const {
        if (object == nullptr || !object->Has(key)) return fallback;
        const tinygltf::Value& v = object->Get(key);
        if (!v.IsArray() || v.ArrayLen() != 3)
            return fail(ErrorCode::kFormatError, what + ": '" + key + "' is not 3 numbers");
        glm::vec3 out;
        for (int i = 0; i < 3; ++i) {
            const tinygltf::Value& c = v.Get(i);
            if (!c.IsNumber() || !std::isfinite(c.GetNumberAsDouble())) {
                return fail(ErrorCode::kFormatError, what + ": '" + key + "' is not 3 finite numbers");
            }
            out[i] = float(c.GetNumberAsDouble());
        }
        return out;
    }

    // KHR_texture_transform of a textureInfo's extensions (identity when absent).
    Result<TextureTransform> texture_transform(const tinygltf::ExtensionMap& extensions,
                                               const std::string& what) const {
        TextureTransform out;
        const tinygltf::Value* ext = extension(extensions, "KHR_texture_transform");
        if (ext == nullptr) return out;
        const std::string where = what + " KHR_texture_transform";
        for (const char* key : {"offset", "scale"}) {
            if (!ext->Has(key)) continue;
            const tinygltf::Value& v = ext->Get(key);
            if (!v.IsArray() || v.ArrayLen() != 2 || !v.Get(0).IsNumber() || !v.Get(1).IsNumber() ||
                !std::isfinite(v.Get(0).GetNumberAsDouble()) || !std::isfinite(v.Get(1).GetNumberAsDouble())) {
                return fail(ErrorCode::kFormatError, where + ": '" + key + "' is not 2 finite numbers");
            }
            const glm::vec2 value(float(v.Get(0).GetNumberAsDouble()), float(v.Get(1).GetNumberAsDouble()));
            (std::string_view(key) == "offset" ? out.offset : out.scale) = value;
        }
        auto rotation = number(ext, "rotation", 0.0f, where);
        if (!rotation) return rotation.error();
        out.rotation = *rotation;
        if (ext->Has("texCoord") && ext->Get("texCoord").IsInt() && ext->Get("texCoord").GetNumberAsInt() > 0) {
            spdlog::warn("{}: {} selects TEXCOORD_{}; TEXCOORD_0 is used instead", label_, where,
                         ext->Get("texCoord").GetNumberAsInt());
        }
        return out;
    }

    // The texture index and extensions of a textureInfo stored as a JSON value inside an extension
    // (tinygltf parses only core textureInfos): index -1 when absent.
    Result<int> extension_texture(const tinygltf::Value* object, const char* key, tinygltf::ExtensionMap& extensions,
                                  const std::string& what) const {
        if (object == nullptr || !object->Has(key)) return -1;
        const tinygltf::Value& info = object->Get(key);
        if (!info.IsObject() || !info.Has("index") || !info.Get("index").IsInt()) {
            return fail(ErrorCode::kFormatError, what + ": '" + key + "' has no texture index");
        }
        if (info.Has("extensions") && info.Get("extensions").IsObject()) {
            const tinygltf::Value& ext = info.Get("extensions");
            for (const std::string& name : ext.Keys()) extensions[name] = ext.Get(name);
        }
        return info.Get("index").GetNumberAsInt();
    }

    Status read_materials() {
        for (size_t m = 0; m < model_.materials.size(); ++m) {
            const tinygltf::Material& src = model_.materials[m];
            const std::string what =
                "material " + std::to_string(m) + (src.name.empty() ? "" : " ('" + src.name + "')");
            const auto& pbr = src.pbrMetallicRoughness;
            Material dst;
            dst.name = src.name;
            if (pbr.baseColorFactor.size() >= 3) {
                dst.base_color = glm::vec3(pbr.baseColorFactor[0], pbr.baseColorFactor[1], pbr.baseColorFactor[2]);
            }
            dst.metallic = float(std::clamp(pbr.metallicFactor, 0.0, 1.0));
            dst.roughness = float(std::clamp(pbr.roughnessFactor, 0.0, 1.0));
            if (src.emissiveFactor.size() >= 3) {
                dst.emission = glm::vec3(src.emissiveFactor[0], src.emissiveFactor[1], src.emissiveFactor[2]);
            }
            auto strength = number(extension(src.extensions, "KHR_materials_emissive_strength"), "emissiveStrength",
                                   1.0f, what + " KHR_materials_emissive_strength");
            if (!strength) return strength.error();
            if (*strength < 0.0f) return fail(ErrorCode::kFormatError, what + " has a negative emissive strength");
            dst.emission *= *strength;
            dst.normal_scale = float(src.normalTexture.scale);
            if (!finite(dst.base_color) || !finite(dst.emission) || !std::isfinite(dst.metallic) ||
                !std::isfinite(dst.roughness) || !std::isfinite(dst.normal_scale)) {
                return fail(ErrorCode::kFormatError, what + " has a non-finite factor");
            }

            // KHR_materials_specular (the factor; the colour and textures are not used).
            const tinygltf::Value* specular = extension(src.extensions, "KHR_materials_specular");
            auto specular_factor = number(specular, "specularFactor", 1.0f, what + " KHR_materials_specular");
            if (!specular_factor) return specular_factor.error();
            dst.specular = std::clamp(*specular_factor, 0.0f, 1.0f);
            if (specular != nullptr && (specular->Has("specularTexture") || specular->Has("specularColorFactor") ||
                                        specular->Has("specularColorTexture"))) {
                spdlog::warn("{}: {} KHR_materials_specular: only specularFactor is used", label_, what);
            }
            // KHR_materials_ior
            auto ior = number(extension(src.extensions, "KHR_materials_ior"), "ior", 1.5f, what + " KHR_materials_ior");
            if (!ior) return ior.error();
            if (*ior == 0.0f) *ior = 1.0f;  // glTF: 0 means "no refraction" (treated as 1)
            if (*ior < 1.0f) return fail(ErrorCode::kFormatError, what + " has an index of refraction below 1");
            dst.ior = *ior;
            // KHR_materials_transmission
            const tinygltf::Value* transmission = extension(src.extensions, "KHR_materials_transmission");
            auto transmission_factor =
                number(transmission, "transmissionFactor", 0.0f, what + " KHR_materials_transmission");
            if (!transmission_factor) return transmission_factor.error();
            dst.transmission = std::clamp(*transmission_factor, 0.0f, 1.0f);
            tinygltf::ExtensionMap transmission_ext;
            auto transmission_index = extension_texture(transmission, "transmissionTexture", transmission_ext,
                                                        what + " KHR_materials_transmission");
            if (!transmission_index) return transmission_index.error();
            // KHR_materials_volume: a closed volume when thicknessFactor > 0, else thin-walled.
            const tinygltf::Value* volume = extension(src.extensions, "KHR_materials_volume");
            const std::string volume_what = what + " KHR_materials_volume";
            auto thickness = number(volume, "thicknessFactor", 0.0f, volume_what);
            if (!thickness) return thickness.error();
            dst.thin_walled = !(*thickness > 0.0f);
            auto distance = number(volume, "attenuationDistance", 0.0f, volume_what);
            if (!distance) return distance.error();
            if (*distance < 0.0f) return fail(ErrorCode::kFormatError, volume_what + ": negative attenuationDistance");
            dst.attenuation_distance = *distance;
            auto attenuation = vec3_of(volume, "attenuationColor", glm::vec3(1.0f), volume_what);
            if (!attenuation) return attenuation.error();
            dst.attenuation_color = glm::clamp(*attenuation, glm::vec3(0.0f), glm::vec3(1.0f));

            for (int tex_coord : {pbr.baseColorTexture.texCoord, pbr.metallicRoughnessTexture.texCoord,
                                  src.normalTexture.texCoord, src.emissiveTexture.texCoord}) {
                if (tex_coord > 0) {
                    spdlog::warn("{}: {} uses TEXCOORD_{}; TEXCOORD_0 is used instead", label_, what, tex_coord);
                    break;
                }
            }
            struct Slot {
                TextureSlot slot;
                int index;
                const tinygltf::ExtensionMap* extensions;
                bool srgb;
                const char* name;
                int32_t* out;
            };
            const Slot slots[] = {
                {TextureSlot::kBaseColor, pbr.baseColorTexture.index, &pbr.baseColorTexture.extensions, true,
                 " base colour", &dst.base_color_texture},
                {TextureSlot::kMetallicRoughness, pbr.metallicRoughnessTexture.index,
                 &pbr.metallicRoughnessTexture.extensions, false, " metallic-roughness",
                 &dst.metallic_roughness_texture},
                {TextureSlot::kNormal, src.normalTexture.index, &src.normalTexture.extensions, false, " normal map",
                 &dst.normal_texture},
                {TextureSlot::kEmissive, src.emissiveTexture.index, &src.emissiveTexture.extensions, true, " emissive",
                 &dst.emissive_texture},
                {TextureSlot::kTransmission, *transmission_index, &transmission_ext, false, " transmission",
                 &dst.transmission_texture},
            };
            for (const Slot& slot : slots) {
                auto index = texture(slot.index, slot.srgb, what + slot.name);
                if (!index) return index.error();
                *slot.out = *index;
                auto transform = texture_transform(*slot.extensions, what + slot.name);
                if (!transform) return transform.error();
                dst.texture_transforms[size_t(slot.slot)] = *transform;
            }
            scene_.materials.push_back(std::move(dst));
        }
        return {};
    }

    // glTF's default material (every factor at its default) for primitives without one.
    uint32_t default_material() {
        if (default_material_ < 0) {
            Material m;
            m.name = "glTF default";
            m.base_color = glm::vec3(1.0f);
            m.metallic = 1.0f;
            m.roughness = 1.0f;
            default_material_ = int32_t(scene_.materials.size());
            scene_.materials.push_back(m);
        }
        return uint32_t(default_material_);
    }

    // ---- nodes --------------------------------------------------------------------------------

    Result<glm::mat4> local_transform(const tinygltf::Node& node, const std::string& what) const {
        glm::mat4 m(1.0f);
        if (!node.matrix.empty()) {
            if (node.matrix.size() != 16)
                return fail(ErrorCode::kFormatError,
                            what + " has a matrix of " + std::to_string(node.matrix.size()) + " numbers, not 16");
            for (int i = 0; i < 16; ++i) glm::value_ptr(m)[i] = float(node.matrix[size_t(i)]);
        } else {
            glm::vec3 t(0.0f);
            glm::quat r(1.0f, 0.0f, 0.0f, 0.0f);
            glm::vec3 s(1.0f);
            if (!node.translation.empty()) {
                if (node.translation.size() != 3) return fail(ErrorCode::kFormatError, what + " has a bad translation");
                t = glm::vec3(node.translation[0], node.translation[1], node.translation[2]);
            }
            if (!node.rotation.empty()) {
                if (node.rotation.size() != 4) return fail(ErrorCode::kFormatError, what + " has a bad rotation");
                r = glm::quat(float(node.rotation[3]), float(node.rotation[0]), float(node.rotation[1]),
                              float(node.rotation[2]));
                const float len = glm::length(r);
                if (!(len > 0.0f) || !std::isfinite(len)) {
                    return fail(ErrorCode::kFormatError, what + " has a zero or non-finite rotation quaternion");
                }
                r = r / len;
            }
            if (!node.scale.empty()) {
                if (node.scale.size() != 3) return fail(ErrorCode::kFormatError, what + " has a bad scale");
                s = glm::vec3(node.scale[0], node.scale[1], node.scale[2]);
            }
            m = glm::translate(glm::mat4(1.0f), t) * glm::mat4_cast(r) * glm::scale(glm::mat4(1.0f), s);
        }
        for (int i = 0; i < 16; ++i) {
            if (!std::isfinite(glm::value_ptr(m)[i])) {
                return fail(ErrorCode::kFormatError, what + " has a non-finite transform");
            }
        }
        return m;
    }

    Status walk_nodes() {
        std::vector<int> roots;
        if (!model_.scenes.empty()) {
            int s = model_.defaultScene >= 0 ? model_.defaultScene : 0;
            if (size_t(s) >= model_.scenes.size()) {
                return fail(ErrorCode::kFormatError, "default scene " + std::to_string(s) + " does not exist (" +
                                                         std::to_string(model_.scenes.size()) + " scenes)");
            }
            roots = model_.scenes[size_t(s)].nodes;
        } else {
            std::vector<bool> is_child(model_.nodes.size(), false);
            for (const tinygltf::Node& node : model_.nodes) {
                for (int c : node.children) {
                    if (c >= 0 && size_t(c) < is_child.size()) is_child[size_t(c)] = true;
                }
            }
            for (size_t n = 0; n < model_.nodes.size(); ++n) {
                if (!is_child[n]) roots.push_back(int(n));
            }
        }

        struct Visit {
            int node;
            glm::mat4 parent;
        };
        std::vector<Visit> stack;
        for (auto it = roots.rbegin(); it != roots.rend(); ++it) stack.push_back(Visit{*it, glm::mat4(1.0f)});
        std::vector<bool> visited(model_.nodes.size(), false);
        while (!stack.empty()) {
            const Visit visit = stack.back();
            stack.pop_back();
            if (visit.node < 0 || size_t(visit.node) >= model_.nodes.size()) {
                return fail(ErrorCode::kFormatError, "refers to node " + std::to_string(visit.node) +
                                                         ", but the file has " + std::to_string(model_.nodes.size()) +
                                                         " nodes");
            }
            const std::string what = "node " + std::to_string(visit.node);
            if (visited[size_t(visit.node)]) {
                return fail(ErrorCode::kFormatError,
                            what + " is reached twice: the node hierarchy has a cycle or a shared child");
            }
            visited[size_t(visit.node)] = true;
            const tinygltf::Node& node = model_.nodes[size_t(visit.node)];
            auto local = local_transform(node, what);
            if (!local) return local.error();
            const glm::mat4 world = visit.parent * *local;

            if (node.mesh >= 0) HIMALAYA_TRY(add_mesh(node.mesh, world, what));
            if (node.camera >= 0) HIMALAYA_TRY(take_camera(node.camera, world, what));
            if (auto it = node.extensions.find("KHR_lights_punctual"); it != node.extensions.end()) {
                if (it->second.IsObject() && it->second.Has("light") && it->second.Get("light").IsNumber()) {
                    HIMALAYA_TRY(take_light(it->second.Get("light").GetNumberAsInt(), world, what));
                }
            }
            for (auto it = node.children.rbegin(); it != node.children.rend(); ++it) {
                stack.push_back(Visit{*it, world});
            }
        }
        return {};
    }

    Status take_camera(int index, const glm::mat4& world, const std::string& what) {
        if (size_t(index) >= model_.cameras.size()) {
            return fail(ErrorCode::kFormatError, what + " refers to camera " + std::to_string(index) +
                                                     ", but the file has " + std::to_string(model_.cameras.size()));
        }
        const tinygltf::Camera& cam = model_.cameras[size_t(index)];
        if (have_camera_ || cam.type != "perspective") return {};
        const auto& p = cam.perspective;
        if (!(p.yfov > 0.0 && p.yfov < 3.14159) || !(p.znear > 0.0) || !std::isfinite(p.znear) ||
            !(p.zfar == 0.0 || (p.zfar > p.znear && std::isfinite(p.zfar)))) {
            return fail(ErrorCode::kFormatError,
                        "camera " + std::to_string(index) + " needs 0 < yfov < pi and 0 < znear < zfar");
        }
        const glm::vec3 position(world * glm::vec4(0.0f, 0.0f, 0.0f, 1.0f));
        const glm::vec3 forward(world * glm::vec4(0.0f, 0.0f, -1.0f, 0.0f));
        const glm::vec3 up(world * glm::vec4(0.0f, 1.0f, 0.0f, 0.0f));
        if (!finite(position) || !(glm::length(forward) > 0.0f) || !(glm::length(glm::cross(forward, up)) > 0.0f)) {
            return fail(ErrorCode::kFormatError,
                        what + " places camera " + std::to_string(index) + " with a degenerate transform");
        }
        scene_.camera.position = position;
        scene_.camera.target = position + glm::normalize(forward);
        scene_.camera.up = glm::normalize(up);
        scene_.camera.vertical_fov_degrees = float(glm::degrees(p.yfov));
        scene_.camera.near_plane = float(p.znear);
        scene_.camera.far_plane = float(p.zfar);  // 0 (infinite) is replaced by fit_camera_planes()
        have_camera_ = true;
        return {};
    }

    Status take_light(int index, const glm::mat4& world, const std::string& what) {
        if (index < 0 || size_t(index) >= model_.lights.size()) {
            return fail(ErrorCode::kFormatError, what + " refers to light " + std::to_string(index) +
                                                     ", but the file has " + std::to_string(model_.lights.size()));
        }
        const tinygltf::Light& light = model_.lights[size_t(index)];
        if (light.type != "directional") {
            spdlog::warn("{}: {} light {} is ignored (only directional lights are used)", label_, light.type, index);
            return {};
        }
        if (have_light_) return {};
        const glm::vec3 towards(world * glm::vec4(0.0f, 0.0f, 1.0f, 0.0f));
        glm::vec3 color(1.0f);
        if (light.color.size() >= 3) color = glm::vec3(light.color[0], light.color[1], light.color[2]);
        if (!(glm::length(towards) > 0.0f) || !finite(towards) || !finite(color) || !std::isfinite(light.intensity)) {
            return fail(ErrorCode::kFormatError, "light " + std::to_string(index) + " is degenerate or not finite");
        }
        scene_.light.direction = glm::normalize(towards);
        scene_.light.color = color;
        scene_.light.intensity = float(light.intensity);
        have_light_ = true;
        return {};
    }

    // ---- meshes -------------------------------------------------------------------------------

    Status add_mesh(int index, const glm::mat4& world, const std::string& node_what) {
        if (size_t(index) >= model_.meshes.size()) {
            return fail(ErrorCode::kFormatError, node_what + " refers to mesh " + std::to_string(index) +
                                                     ", but the file has " + std::to_string(model_.meshes.size()));
        }
        const tinygltf::Mesh& mesh = model_.meshes[size_t(index)];
        for (size_t p = 0; p < mesh.primitives.size(); ++p) {
            const std::string what = "mesh " + std::to_string(index) +
                                     (mesh.name.empty() ? "" : " ('" + mesh.name + "')") + " primitive " +
                                     std::to_string(p);
            HIMALAYA_TRY(add_primitive(mesh.primitives[p], world, what));
        }
        return {};
    }

    Status read_indices(const tinygltf::Primitive& prim, size_t vertex_count, const std::string& what,
                        std::vector<uint32_t>& out) const {
        std::vector<uint32_t> raw;
        if (prim.indices >= 0) {
            auto view = view_accessor(prim.indices, what + " indices", {TINYGLTF_TYPE_SCALAR});
            if (!view) return view.error();
            const int type = view->component_type;
            if (type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
                type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) {
                return fail(ErrorCode::kFormatError, what + " indices must be unsigned integers");
            }
            raw.resize(view->count);
            for (size_t i = 0; i < view->count; ++i) {
                raw[i] = view->index(i);
                if (raw[i] >= vertex_count) {
                    return fail(ErrorCode::kFormatError, what + ": index " + std::to_string(raw[i]) + " (element " +
                                                             std::to_string(i) + ") is out of range for " +
                                                             std::to_string(vertex_count) + " vertices");
                }
            }
        } else {
            raw.resize(vertex_count);
            for (size_t i = 0; i < vertex_count; ++i) raw[i] = uint32_t(i);
        }

        out.clear();
        const int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
        if (mode == TINYGLTF_MODE_TRIANGLES) {
            if (raw.size() % 3 != 0) {
                return fail(ErrorCode::kFormatError,
                            what + " has " + std::to_string(raw.size()) + " vertices or indices, not a multiple of 3");
            }
            out = std::move(raw);
        } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
            for (size_t i = 2; i < raw.size(); ++i) {
                if (i % 2 == 0)
                    out.insert(out.end(), {raw[i - 2], raw[i - 1], raw[i]});
                else
                    out.insert(out.end(), {raw[i - 1], raw[i - 2], raw[i]});
            }
        } else if (mode == TINYGLTF_MODE_TRIANGLE_FAN) {
            for (size_t i = 2; i < raw.size(); ++i) out.insert(out.end(), {raw[i - 1], raw[i], raw[0]});
        } else {
            return fail(ErrorCode::kInternal, what + ": unexpected primitive mode " + std::to_string(mode));
        }
        return {};
    }

    Status add_primitive(const tinygltf::Primitive& prim, const glm::mat4& world, const std::string& what) {
        const int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
        if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
            mode != TINYGLTF_MODE_TRIANGLE_FAN) {
            return fail(ErrorCode::kUnsupported, what + " uses primitive mode " + std::string(mode_name(mode)) + " (" +
                                                     std::to_string(mode) + "); only triangles are supported");
        }
        uint32_t material = 0;
        if (prim.material >= 0) {
            if (size_t(prim.material) >= model_.materials.size()) {
                return fail(ErrorCode::kFormatError, what + " refers to material " + std::to_string(prim.material) +
                                                         ", but the file has " +
                                                         std::to_string(model_.materials.size()) + " materials");
            }
            material = uint32_t(prim.material);
        } else {
            material = default_material();
        }

        const auto attribute = [&](const char* name) {
            auto it = prim.attributes.find(name);
            return it == prim.attributes.end() ? -1 : it->second;
        };
        const int position_accessor = attribute("POSITION");
        if (position_accessor < 0) return fail(ErrorCode::kFormatError, what + " has no POSITION attribute");
        PrimitiveData data;
        HIMALAYA_TRY(read_floats<3>(position_accessor, what + " POSITION", TINYGLTF_TYPE_VEC3, data.positions));
        const size_t vertex_count = data.positions.size();
        vertices_ += vertex_count;
        if (vertices_ > policy_.max_scene_vertices) {
            return fail(ErrorCode::kFormatError, "the scene has more than " +
                                                     std::to_string(policy_.max_scene_vertices) +
                                                     " vertices after instancing (HIMALAYA_MAX_SCENE_VERTICES)");
        }
        auto check_count = [&](size_t count, const char* name) -> Status {
            if (count == vertex_count) return {};
            return fail(ErrorCode::kFormatError, what + " has " + std::to_string(count) + " " + name + " values but " +
                                                     std::to_string(vertex_count) + " positions");
        };
        if (int a = attribute("NORMAL"); a >= 0) {
            HIMALAYA_TRY(read_floats<3>(a, what + " NORMAL", TINYGLTF_TYPE_VEC3, data.normals));
            HIMALAYA_TRY(check_count(data.normals.size(), "NORMAL"));
        }
        if (int a = attribute("TEXCOORD_0"); a >= 0) {
            HIMALAYA_TRY(read_floats<2>(a, what + " TEXCOORD_0", TINYGLTF_TYPE_VEC2, data.uvs));
            HIMALAYA_TRY(check_count(data.uvs.size(), "TEXCOORD_0"));
        }
        if (int a = attribute("TANGENT"); a >= 0) {
            HIMALAYA_TRY(read_floats<4>(a, what + " TANGENT", TINYGLTF_TYPE_VEC4, data.tangents));
            HIMALAYA_TRY(check_count(data.tangents.size(), "TANGENT"));
        }
        HIMALAYA_TRY(read_indices(prim, vertex_count, what, data.indices));
        if (data.indices.empty()) return {};

        // To world space. A mirroring transform reverses the winding (glTF 2.0 §3.7.4).
        const glm::mat3 linear(world);
        const glm::mat3 normal_matrix = glm::inverseTranspose(linear);
        const float det = glm::determinant(linear);
        for (glm::vec3& p : data.positions) {
            p = glm::vec3(world * glm::vec4(p, 1.0f));
            if (!finite(p)) return fail(ErrorCode::kFormatError, what + " has a non-finite world-space position");
        }
        bool normals_ok = !data.normals.empty();
        for (glm::vec3& n : data.normals) {
            n = normal_matrix * n;
            const float len = glm::length(n);
            if (!(len > 1e-20f) || !std::isfinite(len))
                normals_ok = false;
            else
                n /= len;
        }
        for (glm::vec4& t : data.tangents) {
            glm::vec3 v = linear * glm::vec3(t);
            const float len = glm::length(v);
            v = len > 1e-20f && std::isfinite(len) ? v / len : glm::vec3(0.0f);
            t = glm::vec4(v, (t.w < 0.0f ? -1.0f : 1.0f) * (det < 0.0f ? -1.0f : 1.0f));
        }
        if (det < 0.0f) {
            for (size_t i = 0; i + 2 < data.indices.size(); i += 3) std::swap(data.indices[i + 1], data.indices[i + 2]);
        }
        if (!normals_ok) make_flat(data);

        const Material& mat = scene_.materials[material];
        if (data.tangents.empty() && mat.normal_texture >= 0 && !data.uvs.empty()) generate_tangents(data);

        append(material, data);
        return {};
    }

    // Replaces shared vertices by one vertex per triangle corner with the face normal.
    static void make_flat(PrimitiveData& d) {
        PrimitiveData flat;
        for (size_t i = 0; i + 2 < d.indices.size(); i += 3) {
            const uint32_t a = d.indices[i], b = d.indices[i + 1], c = d.indices[i + 2];
            glm::vec3 n = glm::cross(d.positions[b] - d.positions[a], d.positions[c] - d.positions[a]);
            const float len = glm::length(n);
            n = len > 0.0f && std::isfinite(len) ? n / len : glm::vec3(0.0f, 1.0f, 0.0f);
            for (uint32_t v : {a, b, c}) {
                flat.indices.push_back(uint32_t(flat.positions.size()));
                flat.positions.push_back(d.positions[v]);
                flat.normals.push_back(n);
                if (!d.uvs.empty()) flat.uvs.push_back(d.uvs[v]);
                if (!d.tangents.empty()) flat.tangents.push_back(d.tangents[v]);
            }
        }
        d = std::move(flat);
    }

    // Per-vertex tangents from uv derivatives, accumulated over the triangles and made
    // orthogonal to the normal; w holds the bitangent's handedness.
    static void generate_tangents(PrimitiveData& d) {
        std::vector<glm::vec3> tan(d.positions.size(), glm::vec3(0.0f));
        std::vector<glm::vec3> bitan(d.positions.size(), glm::vec3(0.0f));
        for (size_t i = 0; i + 2 < d.indices.size(); i += 3) {
            const uint32_t a = d.indices[i], b = d.indices[i + 1], c = d.indices[i + 2];
            const glm::vec3 e1 = d.positions[b] - d.positions[a];
            const glm::vec3 e2 = d.positions[c] - d.positions[a];
            const glm::vec2 du1 = d.uvs[b] - d.uvs[a];
            const glm::vec2 du2 = d.uvs[c] - d.uvs[a];
            const float r = du1.x * du2.y - du2.x * du1.y;
            if (!(std::fabs(r) > 1e-20f)) continue;
            const glm::vec3 t = (e1 * du2.y - e2 * du1.y) / r;
            const glm::vec3 bt = (e2 * du1.x - e1 * du2.x) / r;
            for (uint32_t v : {a, b, c}) {
                tan[v] += t;
                bitan[v] += bt;
            }
        }
        d.tangents.resize(d.positions.size());
        for (size_t v = 0; v < d.positions.size(); ++v) {
            const glm::vec3 n = d.normals[v];
            glm::vec3 t = tan[v] - n * glm::dot(n, tan[v]);
            if (!(glm::length(t) > 1e-20f) || !finite(t)) {
                t = std::fabs(n.x) < 0.9f ? glm::cross(n, glm::vec3(1, 0, 0)) : glm::cross(n, glm::vec3(0, 1, 0));
            }
            t = glm::normalize(t);
            const float w = glm::dot(glm::cross(n, t), bitan[v]) < 0.0f ? -1.0f : 1.0f;
            d.tangents[v] = glm::vec4(t, w);
        }
    }

    void append(uint32_t material, const PrimitiveData& d) {
        auto [it, inserted] = meshes_.try_emplace(material);
        Mesh& mesh = it->second;
        if (inserted) {
            mesh.name = scene_.materials[material].name;
            mesh.material = material;
            mesh.has_tangents = !d.tangents.empty();
        } else {
            mesh.has_tangents = mesh.has_tangents && !d.tangents.empty();
        }
        const auto base = uint32_t(mesh.vertices.size());
        for (size_t v = 0; v < d.positions.size(); ++v) {
            Vertex out;
            out.position = d.positions[v];
            out.normal = d.normals[v];
            if (!d.uvs.empty()) out.uv = d.uvs[v];
            if (!d.tangents.empty()) out.tangent = d.tangents[v];
            mesh.vertices.push_back(out);
        }
        for (uint32_t i : d.indices) mesh.indices.push_back(base + i);
    }

    // ---- camera framing -----------------------------------------------------------------------

    // A 45° camera on the +z side of the bounding box, slightly above, seeing all of it.
    void frame_camera() {
        const Aabb& b = scene_.bounds;
        const glm::vec3 center = b.center();
        const float radius = std::max(0.5f * glm::length(b.extent()), 1e-3f);
        const float fov = 45.0f;
        const float distance = 1.1f * radius / std::sin(glm::radians(fov) * 0.5f);
        scene_.camera.position = center + distance * glm::normalize(glm::vec3(0.0f, 0.25f, 1.0f));
        scene_.camera.target = center;
        scene_.camera.up = glm::vec3(0.0f, 1.0f, 0.0f);
        scene_.camera.vertical_fov_degrees = fov;
        scene_.camera.near_plane = std::max(distance - radius, distance * 1e-3f) * 0.5f;
        scene_.camera.far_plane = (distance + radius) * 2.0f;
    }

    // Replaces an infinite far plane and re-aims the target at the scene for orbiting.
    void fit_camera_planes() {
        Camera& c = scene_.camera;
        const Aabb& b = scene_.bounds;
        const glm::vec3 forward = glm::normalize(c.target - c.position);
        const float along = glm::dot(b.center() - c.position, forward);
        if (along > 0.0f) c.target = c.position + forward * along;
        if (c.far_plane <= 0.0f) {
            float farthest = 0.0f;
            for (int i = 0; i < 8; ++i) {
                const glm::vec3 corner((i & 1) ? b.max.x : b.min.x, (i & 2) ? b.max.y : b.min.y,
                                       (i & 4) ? b.max.z : b.min.z);
                farthest = std::max(farthest, glm::length(corner - c.position));
            }
            c.far_plane = std::max(2.0f * farthest, 2.0f * c.near_plane);
        }
    }

    fs::path path_;
    std::string label_;
    base::InputPolicy policy_ = base::input_policy();
    GltfFiles files_;
    size_t vertices_ = 0;  // in all primitives read so far (max_scene_vertices)
    tinygltf::Model model_;
    Scene scene_;
    std::map<uint32_t, Mesh> meshes_;  // by material; std::map keeps the order deterministic
    std::map<int, DecodedImage> images_;
    std::map<std::pair<int, bool>, int32_t> textures_;
    int32_t default_material_ = -1;
    bool have_camera_ = false;
    bool have_light_ = false;
};

}  // namespace

Result<Scene> load_gltf(const std::filesystem::path& path) {
    try {
        GltfReader reader(path);
        return reader.read();
    } catch (const std::bad_alloc&) {
        return make_error(ErrorCode::kFormatError, path.string() + ": out of memory while loading (corrupt sizes?)");
    } catch (const std::exception& e) {
        return make_error(ErrorCode::kFormatError, path.string() + ": " + e.what());
    }
}

}  // namespace himalaya::scene
