// OpenEXR: single-part and multi-part files, layers by dotted channel names (Blender multilayer).
#include "formats.h"
#include "io_common.h"

#include <himalaya/base/half.h>
#include <himalaya/base/input_policy.h>

#include <openexr.h>

#include <Iex.h>
#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputPart.h>
#include <ImfMultiPartInputFile.h>
#include <ImfOutputFile.h>
#include <ImfPartType.h>
#include <ImfStdIO.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <exception>
#include <fstream>
#include <map>
#include <mutex>
#include <new>
#include <optional>
#include <utility>

namespace himalaya::io {

namespace fs = std::filesystem;
using namespace detail;

namespace {

// Runs `body`, turning any exception (OpenEXR's Iex::BaseExc included) into an Error.
// OpenEXR's message without its leading 'Cannot read image file "<name>".' sentence (our prefix
// names the file), with a hint where the file ended early.
std::string exr_reason(std::string message) {
    const size_t quote = message.find('"');
    const size_t close = quote == std::string::npos ? quote : message.find("\". ", quote + 1);
    if (close != std::string::npos && close + 3 < message.size()) message.erase(0, close + 3);
    if (message.find("Early end of file") != std::string::npos) message += " (the file is truncated)";
    return base::printable(message);
}

// `code` is the code of an exception's Error (kFormatError when reading, kIoError when writing).
template <typename T, typename Body>
Result<T> guarded(ErrorCode code, const std::string& prefix, Body&& body) {
    try {
        return body();
    } catch (const std::bad_alloc&) {
        return make_error(ErrorCode::kIoError, prefix + "out of memory");
    } catch (const Iex::BaseExc& e) {
        return make_error(code, prefix + exr_reason(e.what()));
    } catch (const std::exception& e) {
        return make_error(code, prefix + exr_reason(e.what()));
    } catch (...) {
        return make_error(ErrorCode::kInternal, prefix + "unknown exception");
    }
}

// Where a channel of ExrInfo lives in the file.
struct ExrChannelRef {
    int part = 0;
    std::string name;  // its name within the part
};

// The layers of an open file, with the location of every channel (parallel to ExrLayer::channels).
struct ExrScan {
    ExrInfo info;
    std::vector<std::vector<ExrChannelRef>> refs;
};

std::string_view short_name(std::string_view full) {
    const size_t dot = full.rfind('.');
    return dot == std::string_view::npos ? full : full.substr(dot + 1);
}

std::string layer_label(const std::string& name) {
    return name.empty() ? "(unnamed)" : "'" + base::printable(name) + "'";
}

// "'ViewLayer.Combined' (R, G, B, A), (unnamed) (Y)": what a file holds, for error messages.
std::string describe_layers(const ExrInfo& info) {
    if (info.layers.empty()) return "no channels";
    std::string text;
    for (const ExrLayer& layer : info.layers) {
        if (!text.empty()) text += ", ";
        text += layer_label(layer.name) + " (";
        for (size_t i = 0; i < layer.channels.size(); ++i) {
            if (i) text += ", ";
            text += base::printable(short_name(layer.channels[i]));
        }
        text += ")";
    }
    return text;
}

Result<ExrScan> scan_exr(Imf::MultiPartInputFile& file, const fs::path& path) {
    ExrScan scan;
    std::map<std::string, size_t> index;
    bool sized = false;
    const bool multi_part = file.parts() > 1;
    for (int p = 0; p < file.parts(); ++p) {
        const Imf::Header& header = file.header(p);
        if (header.hasType() && Imf::isDeepData(header.type())) continue;  // deep data has no flat image
        if (!sized) {
            const Imath::Box2i& window = header.dataWindow();
            scan.info.width = uint32_t(int64_t(window.max.x) - window.min.x + 1);
            scan.info.height = uint32_t(int64_t(window.max.y) - window.min.y + 1);
            sized = true;
        }
        const std::string part_name = multi_part && header.hasName() ? header.name() : std::string();
        for (auto it = header.channels().begin(); it != header.channels().end(); ++it) {
            const std::string raw = it.name();
            std::string full = raw;
            if (!part_name.empty() && raw.rfind(part_name + ".", 0) != 0) full.insert(0, part_name + ".");
            const size_t dot = full.rfind('.');
            const std::string layer = dot == std::string::npos ? std::string() : full.substr(0, dot);
            auto [slot, inserted] = index.try_emplace(layer, scan.info.layers.size());
            if (inserted) {
                scan.info.layers.push_back(ExrLayer{layer, {}});
                scan.refs.emplace_back();
            }
            scan.info.layers[slot->second].channels.push_back(full);
            scan.refs[slot->second].push_back(ExrChannelRef{p, raw});
        }
    }
    if (!sized) return read_error(ErrorCode::kFormatError, path, "the file holds no flat (non-deep) image");

    // OpenEXR lists channels alphabetically; present them as R,G,B,A / X,Y,Z, then the rest.
    const auto rank = [](const std::string& full) {
        constexpr std::string_view kOrder = "RGBAXYZ";
        const std::string_view name = short_name(full);
        const size_t at = name.size() == 1 ? kOrder.find(name[0]) : std::string_view::npos;
        return at == std::string_view::npos ? kOrder.size() : at;
    };
    for (size_t l = 0; l < scan.info.layers.size(); ++l) {
        std::vector<std::pair<std::string, ExrChannelRef>> zipped;
        for (size_t c = 0; c < scan.refs[l].size(); ++c) {
            zipped.emplace_back(std::move(scan.info.layers[l].channels[c]), std::move(scan.refs[l][c]));
        }
        std::stable_sort(zipped.begin(), zipped.end(),
                         [&](const auto& a, const auto& b) { return rank(a.first) < rank(b.first); });
        for (size_t c = 0; c < zipped.size(); ++c) {
            scan.info.layers[l].channels[c] = std::move(zipped[c].first);
            scan.refs[l][c] = std::move(zipped[c].second);
        }
    }
    return scan;
}

std::optional<size_t> find_layer(const ExrInfo& info, std::string_view name) {
    for (size_t i = 0; i < info.layers.size(); ++i) {
        if (info.layers[i].name == name) return i;
    }
    return std::nullopt;
}

std::optional<size_t> find_channel(const ExrLayer& layer, char wanted) {
    for (size_t i = 0; i < layer.channels.size(); ++i) {
        const std::string_view name = short_name(layer.channels[i]);
        if (name.size() == 1 && std::toupper(static_cast<unsigned char>(name[0])) == wanted) return i;
    }
    return std::nullopt;
}

// Indices (into the layer's channels) of the channels to read, in Image order; empty if none fit.
std::vector<size_t> pick_channels(const ExrLayer& layer) {
    const auto r = find_channel(layer, 'R');
    const auto g = find_channel(layer, 'G');
    const auto b = find_channel(layer, 'B');
    if (r && g && b) {
        std::vector<size_t> picked{*r, *g, *b};
        if (const auto a = find_channel(layer, 'A')) picked.push_back(*a);
        return picked;
    }
    const auto x = find_channel(layer, 'X');
    const auto y = find_channel(layer, 'Y');
    const auto z = find_channel(layer, 'Z');
    if (x && y && z) return {*x, *y, *z};
    if (layer.channels.size() == 1) return {0};
    return {};
}

bool has_rgb(const ExrLayer& layer) {
    return find_channel(layer, 'R') && find_channel(layer, 'G') && find_channel(layer, 'B');
}

bool is_combined(const std::string& name) {
    constexpr std::string_view kSuffix = ".Combined";
    return name == "Combined" ||
           (name.size() > kSuffix.size() && name.compare(name.size() - kSuffix.size(), kSuffix.size(), kSuffix) == 0);
}

// The layer read_image reads: see its contract in image_io.h.
Result<size_t> main_layer(const ExrInfo& info, const fs::path& path) {
    const auto unnamed = find_layer(info, "");
    if (unnamed && has_rgb(info.layers[*unnamed])) return *unnamed;
    for (size_t i = 0; i < info.layers.size(); ++i) {
        if (is_combined(info.layers[i].name) && has_rgb(info.layers[i])) return i;
    }
    for (size_t i = 0; i < info.layers.size(); ++i) {
        if (has_rgb(info.layers[i])) return i;
    }
    if (unnamed) return *unnamed;
    if (info.layers.size() == 1) return size_t(0);
    return read_error(ErrorCode::kFormatError, path, "no RGB layer; the file has " + describe_layers(info));
}

Result<base::HostImage> read_scanned_layer(Imf::MultiPartInputFile& file, const ExrScan& scan, size_t layer_index,
                                           const fs::path& path) {
    const ExrLayer& layer = scan.info.layers[layer_index];
    const std::vector<size_t> picked = pick_channels(layer);
    if (picked.empty()) {
        return read_error(ErrorCode::kFormatError, path,
                          "layer " + layer_label(layer.name) +
                              " is not an image (expected channels R,G,B[,A], X,Y,Z or a single one); the file has " +
                              describe_layers(scan.info));
    }
    const auto& refs = scan.refs[layer_index];

    // All picked channels must share one data window (they may lie in several parts).
    const Imath::Box2i window = file.header(refs[picked[0]].part).dataWindow();
    const int64_t width = int64_t(window.max.x) - window.min.x + 1;
    const int64_t height = int64_t(window.max.y) - window.min.y + 1;
    if (width <= 0 || height <= 0) {
        return read_error(ErrorCode::kFormatError, path,
                          "the data window of layer " + layer_label(layer.name) + " is empty");
    }
    if (auto error = check_dimensions(path, uint64_t(width), uint64_t(height))) return *error;
    for (size_t index : picked) {
        const Imf::Header& header = file.header(refs[index].part);
        if (header.dataWindow() != window) {
            return read_error(ErrorCode::kFormatError, path,
                              "the channels of layer " + layer_label(layer.name) + " have different data windows");
        }
        const Imf::Channel* channel = header.channels().findChannel(refs[index].name);
        if (channel && (channel->xSampling != 1 || channel->ySampling != 1)) {
            return read_error(
                ErrorCode::kFormatError, path,
                "channel '" + base::printable(layer.channels[index]) + "' is subsampled, which is unsupported");
        }
    }

    const uint32_t channels = uint32_t(picked.size());
    base::HostImage image(uint32_t(width), uint32_t(height), channels);
    const size_t x_stride = sizeof(float) * channels;
    const size_t y_stride = x_stride * size_t(width);
    std::vector<bool> done(picked.size(), false);
    for (size_t first = 0; first < picked.size(); ++first) {
        if (done[first]) continue;
        const int part_number = refs[picked[first]].part;
        Imf::FrameBuffer frame_buffer;
        for (size_t c = first; c < picked.size(); ++c) {
            if (refs[picked[c]].part != part_number) continue;
            frame_buffer.insert(refs[picked[c]].name,
                                Imf::Slice::Make(Imf::FLOAT, image.pixels.data() + c, window, x_stride, y_stride));
            done[c] = true;
        }
        Imf::InputPart part(file, part_number);
        part.setFrameBuffer(frame_buffer);
        part.readPixels(window.min.y, window.max.y);
    }
    return image;
}

// OpenEXRCore's messages are kept for ours, never printed (its default handler writes to stderr).
thread_local std::string t_exr_core_message;
void keep_exr_error(exr_const_context_t, exr_result_t, const char* message) {
    if (t_exr_core_message.empty() && message != nullptr) t_exr_core_message = message;
}

// Checks the file's structure against its real size before OpenEXR's C++ reader sizes any table
// or buffer from it (that reader trusts a chunk's declared size: a 329-byte file made it allocate
// 1.8 GB): the headers as OpenEXRCore (the stricter parser) reads them, every flat part's data
// window within the input policy, at most one chunk per 8 bytes of file, and every chunk of level
// 0 (scanline blocks, or tiles) inside the file.
Status check_exr_structure(const fs::path& path, uint64_t file_size) {
    const base::InputPolicy policy = base::input_policy();
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = &keep_exr_error;
    const int side = int(std::min<uint64_t>(policy.max_image_side, uint64_t(INT32_MAX)));
    init.max_image_width = init.max_image_height = side;
    init.max_tile_width = init.max_tile_height = side;
    exr_context_t ctx = nullptr;
    t_exr_core_message.clear();
    // A complaint while parsing counts as a failure even when OpenEXRCore goes on (e.g. an
    // attribute claiming 1.7 GB, which the C++ reader would allocate).
    if (const exr_result_t r = exr_start_read(&ctx, path.c_str(), &init);
        r != EXR_ERR_SUCCESS || !t_exr_core_message.empty()) {
        exr_finish(&ctx);
        std::string why = t_exr_core_message.empty() ? exr_get_default_error_message(r) : t_exr_core_message;
        // OpenEXRCore's messages start with the file name: ours names it already.
        const std::string name = path.string() + ": ";
        if (why.rfind(name, 0) == 0) why.erase(0, name.size());
        return read_error(ErrorCode::kFormatError, path, "bad OpenEXR header: " + base::printable(why));
    }
    struct Finish {
        exr_context_t* ctx;
        ~Finish() { exr_finish(ctx); }
    } finish{&ctx};
    const auto bad = [&](const std::string& what) { return read_error(ErrorCode::kFormatError, path, what); };
    int parts = 0;
    if (exr_get_count(ctx, &parts) != EXR_ERR_SUCCESS) return {};
    for (int p = 0; p < parts; ++p) {
        exr_storage_t storage = EXR_STORAGE_SCANLINE;
        exr_attr_box2i_t window{};
        int32_t chunks = 0;
        if (exr_get_storage(ctx, p, &storage) != EXR_ERR_SUCCESS ||
            exr_get_data_window(ctx, p, &window) != EXR_ERR_SUCCESS ||
            exr_get_chunk_count(ctx, p, &chunks) != EXR_ERR_SUCCESS) {
            return {};
        }
        if (storage != EXR_STORAGE_SCANLINE && storage != EXR_STORAGE_TILED) continue;  // deep: not read
        const int64_t width = int64_t(window.max.x) - window.min.x + 1;
        const int64_t height = int64_t(window.max.y) - window.min.y + 1;
        if (width <= 0 || height <= 0) continue;  // read_scanned_layer names the empty window
        if (Status st = base::check_image_size(uint64_t(width), uint64_t(height), file_size, policy); !st) {
            return bad(st.error().message);
        }
        if (chunks < 0 || uint64_t(chunks) > file_size / 8) {
            return bad("it declares " + std::to_string(chunks) + " pixel blocks, more than a " +
                       std::to_string(file_size) + "-byte file can hold (the file is truncated or corrupt)");
        }
        exr_chunk_info_t chunk{};
        const auto check_chunk = [&](exr_result_t r, const std::string& where) -> Status {
            if (r != EXR_ERR_SUCCESS) {
                return bad("the pixel block at " + where + " is unreadable (" +
                           std::string(exr_get_default_error_message(r)) + "; the file is truncated or corrupt)");
            }
            if (chunk.data_offset > file_size || chunk.packed_size > file_size - chunk.data_offset) {
                return bad("the pixel block at " + where + " claims " + std::to_string(chunk.packed_size) +
                           " bytes at offset " + std::to_string(chunk.data_offset) + " of a " +
                           std::to_string(file_size) + "-byte file (the file is truncated)");
            }
            return {};
        };
        if (storage == EXR_STORAGE_SCANLINE) {
            int32_t lines = 0;
            if (exr_get_scanlines_per_chunk(ctx, p, &lines) != EXR_ERR_SUCCESS || lines <= 0) return {};
            for (int64_t y = window.min.y; y <= window.max.y; y += lines) {
                HIMALAYA_TRY(
                    check_chunk(exr_read_scanline_chunk_info(ctx, p, int(y), &chunk), "line " + std::to_string(y)));
            }
        } else {
            int32_t tile_w = 0, tile_h = 0, level_w = 0, level_h = 0;
            if (exr_get_tile_sizes(ctx, p, 0, 0, &tile_w, &tile_h) != EXR_ERR_SUCCESS ||
                exr_get_level_sizes(ctx, p, 0, 0, &level_w, &level_h) != EXR_ERR_SUCCESS || tile_w <= 0 ||
                tile_h <= 0) {
                return {};
            }
            const int64_t tiles_x = (int64_t(level_w) + tile_w - 1) / tile_w;
            const int64_t tiles_y = (int64_t(level_h) + tile_h - 1) / tile_h;
            if (tiles_x * tiles_y > int64_t(chunks)) return bad("its tiles outnumber its pixel blocks");
            for (int64_t ty = 0; ty < tiles_y; ++ty) {
                for (int64_t tx = 0; tx < tiles_x; ++tx) {
                    HIMALAYA_TRY(check_chunk(exr_read_tile_chunk_info(ctx, p, int(tx), int(ty), 0, 0, &chunk),
                                             "tile " + std::to_string(tx) + "," + std::to_string(ty)));
                }
            }
        }
    }
    return {};
}

// Opens an EXR file (after checking it exists and carries the OpenEXR magic number) and runs
// `body(file, scan)`, turning OpenEXR exceptions into errors that name the file.
template <typename T, typename Body>
Result<T> with_exr(const fs::path& path, Body&& body) {
    {
        auto opened = open_for_read(path);
        if (!opened) return opened.error();
        std::array<unsigned char, 4> magic{};
        const std::array<unsigned char, 4> expected{0x76, 0x2f, 0x31, 0x01};
        if (std::fread(magic.data(), 1, magic.size(), opened->get()) != magic.size() || magic != expected) {
            return read_error(ErrorCode::kFormatError, path, "not an OpenEXR file (bad magic number)");
        }
    }
    std::error_code ec;
    const uintmax_t file_size = fs::file_size(path, ec);
    if (ec) return read_error(ErrorCode::kIoError, path, ec.message());
    HIMALAYA_TRY(check_exr_structure(path, uint64_t(file_size)));
    return guarded<T>(ErrorCode::kFormatError, "cannot read " + quoted(path) + ": ", [&]() -> Result<T> {
        // OpenEXR's own header sanity check refuses windows and tiles over the policy's side
        // before it sizes any table. Its limits are unguarded process-wide statics: set once, at
        // the first read, from the policy of that moment.
        static std::once_flag once;
        std::call_once(once, [] {
            const int side = int(std::min<uint64_t>(base::input_policy().max_image_side, uint64_t(INT32_MAX)));
            Imf::Header::setMaxImageSize(side, side);
            Imf::Header::setMaxTileSize(side, side);
        });
        Imf::MultiPartInputFile file(path.c_str());
        auto scan = scan_exr(file, path);
        if (!scan) return scan.error();
        return body(file, *scan);
    });
}

}  // namespace

namespace detail {

Result<base::HostImage> read_exr(const fs::path& path) {
    return with_exr<base::HostImage>(
        path, [&](Imf::MultiPartInputFile& file, const ExrScan& scan) -> Result<base::HostImage> {
            auto layer = main_layer(scan.info, path);
            if (!layer) return layer.error();
            return read_scanned_layer(file, scan, *layer, path);
        });
}

Status write_exr(const fs::path& temp, const fs::path& shown, const base::HostImage& image,
                 const WriteOptions& options) {
    static constexpr std::array<const char*, 1> kGray{"Y"};
    static constexpr std::array<const char*, 3> kRgb{"R", "G", "B"};
    static constexpr std::array<const char*, 4> kRgba{"R", "G", "B", "A"};
    const char* const* names = image.channels == 1 ? kGray.data() : (image.channels == 3 ? kRgb.data() : kRgba.data());

    auto written = guarded<bool>(ErrorCode::kIoError, "cannot write " + quoted(shown) + ": ", [&]() -> Result<bool> {
        const Imf::PixelType type = options.half_float ? Imf::HALF : Imf::FLOAT;
        Imf::Header header(int(image.width), int(image.height));
        for (uint32_t c = 0; c < image.channels; ++c) header.channels().insert(names[c], Imf::Channel(type));

        std::vector<uint16_t> halves;
        char* base = reinterpret_cast<char*>(const_cast<float*>(image.pixels.data()));
        size_t value_size = sizeof(float);
        if (options.half_float) {
            halves.resize(image.pixels.size());
            std::transform(image.pixels.begin(), image.pixels.end(), halves.begin(), base::float_to_half);
            base = reinterpret_cast<char*>(halves.data());
            value_size = sizeof(uint16_t);
        }
        const size_t x_stride = value_size * image.channels;
        const size_t y_stride = x_stride * image.width;
        Imf::FrameBuffer frame_buffer;
        for (uint32_t c = 0; c < image.channels; ++c) {
            frame_buffer.insert(names[c], Imf::Slice(type, base + c * value_size, x_stride, y_stride));
        }

        std::ofstream stream(temp, std::ios::binary | std::ios::trunc);
        if (!stream) return write_error(ErrorCode::kIoError, shown, errno_text(errno ? errno : EIO));
        {
            Imf::StdOFStream exr_stream(stream, shown.c_str());
            Imf::OutputFile out(exr_stream, header);
            out.setFrameBuffer(frame_buffer);
            out.writePixels(int(image.height));
        }  // the OutputFile writes its offset table here
        stream.close();
        if (!stream) return write_error(ErrorCode::kIoError, shown, errno_text(errno ? errno : EIO));
        return true;
    });
    if (!written) return written.error();
    return {};
}

}  // namespace detail

Result<ExrInfo> read_exr_info(const fs::path& path) {
    return with_exr<ExrInfo>(
        path, [](Imf::MultiPartInputFile&, const ExrScan& scan) -> Result<ExrInfo> { return scan.info; });
}

Result<base::HostImage> read_exr_layer(const fs::path& path, std::string_view layer) {
    return with_exr<base::HostImage>(
        path, [&](Imf::MultiPartInputFile& file, const ExrScan& scan) -> Result<base::HostImage> {
            const auto index = find_layer(scan.info, layer);
            if (!index) {
                return read_error(
                    ErrorCode::kNotFound, path,
                    "no layer " + layer_label(std::string(layer)) + "; the file has " + describe_layers(scan.info));
            }
            return read_scanned_layer(file, scan, *index, path);
        });
}

Result<DenoiseInputs> read_denoise_inputs(const fs::path& path, std::string_view view_layer) {
    return with_exr<DenoiseInputs>(
        path, [&](Imf::MultiPartInputFile& file, const ExrScan& scan) -> Result<DenoiseInputs> {
            const ExrInfo& info = scan.info;
            std::optional<std::string> prefix;  // "<view>." of the chosen Blender view layer
            if (!view_layer.empty()) {
                prefix = std::string(view_layer) + ".";
                if (!find_layer(info, *prefix + "Combined") && !find_layer(info, *prefix + "Noisy Image")) {
                    return read_error(ErrorCode::kNotFound, path,
                                      "no view layer '" + base::printable(view_layer) + "' (no layer '" +
                                          base::printable(*prefix) + "Combined'); the file has " +
                                          describe_layers(info));
                }
            } else {
                std::vector<std::string> views;
                for (const ExrLayer& layer : info.layers) {
                    if (is_combined(layer.name)) views.push_back(layer.name.substr(0, layer.name.size() - 8));
                }
                if (views.size() > 1) {
                    std::string names;
                    for (const std::string& view : views) {
                        names += (names.empty() ? "'" : ", '") + base::printable(view.substr(0, view.size() - 1)) + "'";
                    }
                    return read_error(ErrorCode::kInvalidArgument, path,
                                      "it holds several view layers (" + names + "); choose one");
                }
                if (views.size() == 1) prefix = views[0];
            }

            DenoiseInputs inputs;
            if (!prefix) {  // a plain RGB(A) file
                auto layer = main_layer(info, path);
                if (!layer) return layer.error();
                auto color = read_scanned_layer(file, scan, *layer, path);
                if (!color) return color.error();
                inputs.color = std::move(*color);
                return inputs;
            }
            auto color_layer = find_layer(info, *prefix + "Noisy Image");
            if (!color_layer) color_layer = find_layer(info, *prefix + "Combined");
            auto color = read_scanned_layer(file, scan, *color_layer, path);
            if (!color) return color.error();
            inputs.color = std::move(*color);

            const auto read_aux = [&](const char* pass, base::HostImage& out) -> Status {
                const auto index = find_layer(info, *prefix + pass);
                if (!index) return {};
                auto aux = read_scanned_layer(file, scan, *index, path);
                if (!aux) return aux.error();
                if (aux->width != inputs.color.width || aux->height != inputs.color.height) {
                    return read_error(ErrorCode::kFormatError, path,
                                      "layer '" + base::printable(*prefix) + pass + "' is " +
                                          dims_text(aux->width, aux->height) + " but the colour is " +
                                          dims_text(inputs.color.width, inputs.color.height));
                }
                out = std::move(*aux);
                return {};
            };
            HIMALAYA_TRY(read_aux("Denoising Albedo", inputs.albedo));
            HIMALAYA_TRY(read_aux("Denoising Normal", inputs.normal));
            return inputs;
        });
}

}  // namespace himalaya::io
