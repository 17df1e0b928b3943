#include <himalaya/io/image_io.h>

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfMultiPartOutputFile.h>
#include <ImfOutputFile.h>
#include <ImfOutputPart.h>
#include <ImfPartType.h>
#include <ImfTiledOutputFile.h>
#include <gtest/gtest.h>
#include <half.h>
#include <png.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "support/test_paths.h"

namespace fs = std::filesystem;
using himalaya::ErrorCode;
using himalaya::Status;
using namespace himalaya::io;
using namespace himalaya::base;  // NOLINT: test code

namespace {

// ---- helpers ---------------------------------------------------------------------------------

void put(const fs::path& path, const std::string& bytes) {
    std::ofstream(path, std::ios::binary) << bytes;
}

std::string get(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

size_t entry_count(const fs::path& dir) {
    return size_t(std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}

// Floats exact in binary32, with negatives, fractions and large values.
HostImage pattern(uint32_t w, uint32_t h, uint32_t c, float seed = 0.0f) {
    HostImage image(w, h, c);
    for (uint32_t y = 0; y < h; ++y)
        for (uint32_t x = 0; x < w; ++x)
            for (uint32_t k = 0; k < c; ++k)
                image.at(x, y, k) = (float(x * 7 + y * 13 + k * 3) + seed) * 0.37f - 5.0f + (x == 1 ? 1e6f : 0.0f);
    return image;
}

// Values an 8-bit PNG stores exactly (k / 255).
HostImage unorm8_pattern(uint32_t w, uint32_t h, uint32_t c) {
    HostImage image(w, h, c);
    for (size_t i = 0; i < image.pixels.size(); ++i) image.pixels[i] = float((i * 37 + 11) % 256) / 255.0f;
    return image;
}

void expect_same(const HostImage& a, const HostImage& b) {
    ASSERT_EQ(a.width, b.width);
    ASSERT_EQ(a.height, b.height);
    ASSERT_EQ(a.channels, b.channels);
    for (size_t i = 0; i < a.pixels.size(); ++i) ASSERT_EQ(a.pixels[i], b.pixels[i]) << "value " << i;
}

void expect_near_half(const HostImage& expected, const HostImage& actual) {
    ASSERT_EQ(expected.width, actual.width);
    ASSERT_EQ(expected.height, actual.height);
    ASSERT_EQ(expected.channels, actual.channels);
    for (size_t i = 0; i < expected.pixels.size(); ++i) {
        const float e = expected.pixels[i];
        if (std::fabs(e) > 65504.0f) {
            ASSERT_TRUE(std::isinf(actual.pixels[i])) << "value " << i;
            continue;
        }
        // binary16 keeps 11 significant bits: relative error <= 2^-11 (plus subnormal slack).
        ASSERT_NEAR(actual.pixels[i], e, std::fabs(e) / 2048.0f + 1e-7f) << "value " << i;
    }
}

// Value of channel `k` of a synthetic EXR at (x, y): exact in half precision.
float channel_value(int k, int x, int y) {
    return float(k) + 0.5f * float(x) + 0.25f * float(y);
}

struct ExrChannel {
    std::string name;
    int value_index;  // which channel_value() it holds
};

// A single-part EXR with arbitrary (e.g. Blender-style dotted) channel names, all HALF.
void write_exr_channels(const fs::path& path, int w, int h, const std::vector<ExrChannel>& channels) {
    Imf::Header header(w, h);
    std::vector<std::vector<Imath::half>> planes;
    for (const ExrChannel& ch : channels) {
        header.channels().insert(ch.name, Imf::Channel(Imf::HALF));
        std::vector<Imath::half> plane(size_t(w) * h);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) plane[size_t(y) * w + x] = Imath::half(channel_value(ch.value_index, x, y));
        planes.push_back(std::move(plane));
    }
    Imf::FrameBuffer fb;
    for (size_t i = 0; i < channels.size(); ++i) {
        fb.insert(channels[i].name, Imf::Slice(Imf::HALF, reinterpret_cast<char*>(planes[i].data()),
                                               sizeof(Imath::half), sizeof(Imath::half) * size_t(w)));
    }
    Imf::OutputFile out(path.c_str(), header);
    out.setFrameBuffer(fb);
    out.writePixels(h);
}

struct ExrPart {
    std::string name;
    std::vector<ExrChannel> channels;
};

// A multi-part EXR, one scanline part per entry, FLOAT channels.
void write_exr_parts(const fs::path& path, int w, int h, const std::vector<ExrPart>& parts) {
    std::vector<Imf::Header> headers;
    for (const ExrPart& part : parts) {
        Imf::Header header(w, h);
        header.setName(part.name);
        header.setType(Imf::SCANLINEIMAGE);
        for (const ExrChannel& ch : part.channels) header.channels().insert(ch.name, Imf::Channel(Imf::FLOAT));
        headers.push_back(header);
    }
    Imf::MultiPartOutputFile file(path.c_str(), headers.data(), int(headers.size()));
    for (size_t p = 0; p < parts.size(); ++p) {
        std::vector<std::vector<float>> planes;
        Imf::FrameBuffer fb;
        for (const ExrChannel& ch : parts[p].channels) {
            std::vector<float> plane(size_t(w) * h);
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) plane[size_t(y) * w + x] = channel_value(ch.value_index, x, y);
            planes.push_back(std::move(plane));
        }
        for (size_t i = 0; i < planes.size(); ++i) {
            fb.insert(parts[p].channels[i].name, Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(planes[i].data()),
                                                            sizeof(float), sizeof(float) * size_t(w)));
        }
        Imf::OutputPart out(file, int(p));
        out.setFrameBuffer(fb);
        out.writePixels(h);
    }
}

// Checks that `image` holds channel_value(first + k, x, y) in its channel k.
void expect_channels(const HostImage& image, uint32_t w, uint32_t h, const std::vector<int>& value_indices) {
    ASSERT_EQ(image.width, w);
    ASSERT_EQ(image.height, h);
    ASSERT_EQ(image.channels, value_indices.size());
    for (uint32_t y = 0; y < h; ++y)
        for (uint32_t x = 0; x < w; ++x)
            for (uint32_t k = 0; k < image.channels; ++k)
                ASSERT_EQ(image.at(x, y, k), channel_value(value_indices[k], int(x), int(y)))
                    << "x " << x << " y " << y << " channel " << k;
}

// Blender's multilayer channel names for view layer `view`, values 0..10 by channel.
std::vector<ExrChannel> blender_channels(const std::string& view, int offset = 0) {
    return {{view + ".Combined.R", offset + 0},
            {view + ".Combined.G", offset + 1},
            {view + ".Combined.B", offset + 2},
            {view + ".Combined.A", offset + 3},
            {view + ".Denoising Albedo.R", offset + 4},
            {view + ".Denoising Albedo.G", offset + 5},
            {view + ".Denoising Albedo.B", offset + 6},
            {view + ".Denoising Normal.X", offset + 7},
            {view + ".Denoising Normal.Y", offset + 8},
            {view + ".Denoising Normal.Z", offset + 9},
            {view + ".Depth.Z", offset + 10}};
}

void expect_error(const himalaya::Error& error, ErrorCode code, const fs::path& path) {
    EXPECT_EQ(error.code, code) << error.message;
    EXPECT_NE(error.message.find("'" + path.string() + "'"), std::string::npos) << error.message;
    EXPECT_EQ(error.message.find('\n'), std::string::npos) << error.message;
}

std::string pfm_bytes(const std::string& header, size_t floats) {
    return header + std::string(floats * 4, '\0');
}

}  // namespace

// ---- EXR round trips -------------------------------------------------------------------------

TEST(ImageIo, ExrFloatRoundTripIsExact) {
    const fs::path dir = himalaya::test::output_dir();
    for (uint32_t channels : {1u, 3u, 4u}) {
        const fs::path path = dir / ("float" + std::to_string(channels) + ".exr");
        const HostImage image = pattern(5, 3, channels);
        ASSERT_TRUE(write_image(path, image));
        auto read = read_image(path);
        ASSERT_TRUE(read) << read.error().message;
        expect_same(image, *read);
    }
}

TEST(ImageIo, ExrHalfRoundTripKeepsHalfPrecision) {
    const fs::path dir = himalaya::test::output_dir();
    for (uint32_t channels : {3u, 4u}) {
        const fs::path path = dir / ("half" + std::to_string(channels) + ".exr");
        HostImage image = pattern(6, 4, channels);
        image.at(0, 0, 0) = 1e-6f;  // subnormal in half
        ASSERT_TRUE(write_image(path, image, WriteOptions{.half_float = true}));
        {
            Imf::InputFile file(path.c_str());
            EXPECT_EQ(file.header().channels().findChannel("R")->type, Imf::HALF);
        }
        auto read = read_image(path);
        ASSERT_TRUE(read) << read.error().message;
        expect_near_half(image, *read);
    }
}

TEST(ImageIo, ExrExtensionIsCaseInsensitiveAndNaNSurvives) {
    const fs::path path = himalaya::test::output_dir() / "upper.EXR";
    HostImage image = pattern(2, 2, 3);
    image.at(1, 1, 2) = std::numeric_limits<float>::quiet_NaN();
    ASSERT_TRUE(write_image(path, image));
    auto read = read_image(path);
    ASSERT_TRUE(read) << read.error().message;
    EXPECT_TRUE(std::isnan(read->at(1, 1, 2)));
    EXPECT_EQ(read->at(0, 1, 1), image.at(0, 1, 1));
}

TEST(ImageIo, ExrDataWindowWithOffsetOrigin) {
    const fs::path path = himalaya::test::output_dir() / "window.exr";
    Imf::Header header(Imath::Box2i(Imath::V2i(0, 0), Imath::V2i(99, 99)),
                       Imath::Box2i(Imath::V2i(10, 20), Imath::V2i(13, 21)));
    header.channels().insert("R", Imf::Channel(Imf::FLOAT));
    header.channels().insert("G", Imf::Channel(Imf::FLOAT));
    header.channels().insert("B", Imf::Channel(Imf::FLOAT));
    std::vector<float> rgb(size_t{4} * 2 * 3);
    for (size_t i = 0; i < rgb.size(); ++i) rgb[i] = float(i);
    Imf::FrameBuffer fb;
    for (int c = 0; c < 3; ++c) {
        fb.insert(std::string(1, "RGB"[c]), Imf::Slice::Make(Imf::FLOAT, rgb.data() + c, header.dataWindow(), 12, 48));
    }
    {
        Imf::OutputFile out(path.c_str(), header);
        out.setFrameBuffer(fb);
        out.writePixels(2);
    }
    auto read = read_image(path);
    ASSERT_TRUE(read) << read.error().message;
    EXPECT_EQ(read->width, 4u);
    EXPECT_EQ(read->height, 2u);
    EXPECT_EQ(read->pixels, rgb);
}

TEST(ImageIo, ExrTiledFileIsRead) {
    const fs::path path = himalaya::test::output_dir() / "tiled.exr";
    const HostImage image = pattern(5, 3, 3);
    Imf::Header header(5, 3);
    header.setTileDescription(Imf::TileDescription(2, 2, Imf::ONE_LEVEL));
    Imf::FrameBuffer fb;
    for (int c = 0; c < 3; ++c) {
        const std::string name(1, "RGB"[c]);
        header.channels().insert(name, Imf::Channel(Imf::FLOAT));
        fb.insert(name,
                  Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(const_cast<float*>(image.pixels.data() + c)), 12, 60));
    }
    {
        Imf::TiledOutputFile out(path.c_str(), header);
        out.setFrameBuffer(fb);
        out.writeTiles(0, out.numXTiles() - 1, 0, out.numYTiles() - 1);
    }
    auto read = read_image(path);
    ASSERT_TRUE(read) << read.error().message;
    expect_same(image, *read);
}

// ---- multilayer EXR ---------------------------------------------------------------------------

TEST(ImageIo, BlenderSinglePartMultilayer) {
    const fs::path path = himalaya::test::output_dir() / "blender.exr";
    write_exr_channels(path, 4, 3, blender_channels("ViewLayer"));

    auto info = read_exr_info(path);
    ASSERT_TRUE(info) << info.error().message;
    EXPECT_EQ(info->width, 4u);
    EXPECT_EQ(info->height, 3u);
    std::vector<std::string> names;
    for (const ExrLayer& layer : info->layers) names.push_back(layer.name);
    EXPECT_EQ(names, (std::vector<std::string>{"ViewLayer.Combined", "ViewLayer.Denoising Albedo",
                                               "ViewLayer.Denoising Normal", "ViewLayer.Depth"}));
    for (const ExrLayer& layer : info->layers) {
        if (layer.name == "ViewLayer.Denoising Normal") {
            EXPECT_EQ(layer.channels,
                      (std::vector<std::string>{"ViewLayer.Denoising Normal.X", "ViewLayer.Denoising Normal.Y",
                                                "ViewLayer.Denoising Normal.Z"}));
        }
    }

    auto combined = read_exr_layer(path, "ViewLayer.Combined");
    ASSERT_TRUE(combined) << combined.error().message;
    expect_channels(*combined, 4, 3, {0, 1, 2, 3});
    auto normal = read_exr_layer(path, "ViewLayer.Denoising Normal");
    ASSERT_TRUE(normal) << normal.error().message;
    expect_channels(*normal, 4, 3, {7, 8, 9});
    auto depth = read_exr_layer(path, "ViewLayer.Depth");
    ASSERT_TRUE(depth) << depth.error().message;
    expect_channels(*depth, 4, 3, {10});

    auto inputs = read_denoise_inputs(path);
    ASSERT_TRUE(inputs) << inputs.error().message;
    expect_channels(inputs->color, 4, 3, {0, 1, 2, 3});
    expect_channels(inputs->albedo, 4, 3, {4, 5, 6});
    expect_channels(inputs->normal, 4, 3, {7, 8, 9});

    auto picked = read_image(path);  // read_image picks the Combined pass
    ASSERT_TRUE(picked) << picked.error().message;
    expect_channels(*picked, 4, 3, {0, 1, 2, 3});
}

TEST(ImageIo, BlenderMultiPartMultilayer) {
    const fs::path path = himalaya::test::output_dir() / "multipart.exr";
    write_exr_parts(path, 3, 2,
                    {{"ViewLayer.Combined", {{"R", 0}, {"G", 1}, {"B", 2}, {"A", 3}}},
                     {"ViewLayer.Denoising Albedo", {{"R", 4}, {"G", 5}, {"B", 6}}},
                     // channel names that already carry the part's name are not prefixed twice
                     {"ViewLayer.Denoising Normal",
                      {{"ViewLayer.Denoising Normal.X", 7},
                       {"ViewLayer.Denoising Normal.Y", 8},
                       {"ViewLayer.Denoising Normal.Z", 9}}}});
    auto info = read_exr_info(path);
    ASSERT_TRUE(info) << info.error().message;
    ASSERT_EQ(info->layers.size(), 3u);
    EXPECT_EQ(info->layers[0].name, "ViewLayer.Combined");
    EXPECT_EQ(info->layers[0].channels, (std::vector<std::string>{"ViewLayer.Combined.R", "ViewLayer.Combined.G",
                                                                  "ViewLayer.Combined.B", "ViewLayer.Combined.A"}));
    EXPECT_EQ(info->layers[2].name, "ViewLayer.Denoising Normal");

    auto albedo = read_exr_layer(path, "ViewLayer.Denoising Albedo");
    ASSERT_TRUE(albedo) << albedo.error().message;
    expect_channels(*albedo, 3, 2, {4, 5, 6});

    auto inputs = read_denoise_inputs(path);
    ASSERT_TRUE(inputs) << inputs.error().message;
    expect_channels(inputs->color, 3, 2, {0, 1, 2, 3});
    expect_channels(inputs->albedo, 3, 2, {4, 5, 6});
    expect_channels(inputs->normal, 3, 2, {7, 8, 9});
}

TEST(ImageIo, DenoiseInputsOfAPlainRgbExrHaveNoAux) {
    const fs::path path = himalaya::test::output_dir() / "plain.exr";
    const HostImage image = pattern(3, 3, 3);
    ASSERT_TRUE(write_image(path, image));
    auto inputs = read_denoise_inputs(path);
    ASSERT_TRUE(inputs) << inputs.error().message;
    expect_same(image, inputs->color);
    EXPECT_TRUE(inputs->albedo.empty());
    EXPECT_TRUE(inputs->normal.empty());
}

TEST(ImageIo, DenoiseInputsWithoutAuxPassesAndWithNoisyImage) {
    const fs::path path = himalaya::test::output_dir() / "noisy.exr";
    write_exr_channels(path, 2, 2,
                       {{"V.Combined.R", 0},
                        {"V.Combined.G", 1},
                        {"V.Combined.B", 2},
                        {"V.Noisy Image.R", 3},
                        {"V.Noisy Image.G", 4},
                        {"V.Noisy Image.B", 5}});
    auto inputs = read_denoise_inputs(path);
    ASSERT_TRUE(inputs) << inputs.error().message;
    expect_channels(inputs->color, 2, 2, {3, 4, 5});  // the un-denoised beauty wins
    EXPECT_TRUE(inputs->albedo.empty());
    EXPECT_TRUE(inputs->normal.empty());
}

TEST(ImageIo, DenoiseInputsWithSeveralViewLayers) {
    const fs::path path = himalaya::test::output_dir() / "views.exr";
    std::vector<ExrChannel> channels = blender_channels("Front");
    for (const ExrChannel& ch : blender_channels("Back", 20)) channels.push_back(ch);
    write_exr_channels(path, 2, 2, channels);

    auto ambiguous = read_denoise_inputs(path);
    ASSERT_FALSE(ambiguous);
    expect_error(ambiguous.error(), ErrorCode::kInvalidArgument, path);
    EXPECT_NE(ambiguous.error().message.find("'Back'"), std::string::npos) << ambiguous.error().message;
    EXPECT_NE(ambiguous.error().message.find("'Front'"), std::string::npos) << ambiguous.error().message;

    auto back = read_denoise_inputs(path, "Back");
    ASSERT_TRUE(back) << back.error().message;
    expect_channels(back->color, 2, 2, {20, 21, 22, 23});
    expect_channels(back->normal, 2, 2, {27, 28, 29});

    auto missing = read_denoise_inputs(path, "Side");
    ASSERT_FALSE(missing);
    expect_error(missing.error(), ErrorCode::kNotFound, path);
}

TEST(ImageIo, MissingExrLayerIsNotFoundAndListsLayers) {
    const fs::path path = himalaya::test::output_dir() / "blender.exr";
    write_exr_channels(path, 2, 2, blender_channels("ViewLayer"));
    auto read = read_exr_layer(path, "ViewLayer.Shadow");
    ASSERT_FALSE(read);
    expect_error(read.error(), ErrorCode::kNotFound, path);
    const std::string& message = read.error().message;
    EXPECT_NE(message.find("'ViewLayer.Shadow'"), std::string::npos) << message;
    EXPECT_NE(message.find("'ViewLayer.Denoising Albedo' (R, G, B)"), std::string::npos) << message;
}

TEST(ImageIo, ExrWithoutColourChannelsIsAFormatError) {
    const fs::path path = himalaya::test::output_dir() / "uv.exr";
    write_exr_channels(path, 2, 2, {{"U", 0}, {"V", 1}});
    auto read = read_image(path);
    ASSERT_FALSE(read);
    expect_error(read.error(), ErrorCode::kFormatError, path);
    EXPECT_NE(read.error().message.find("(U, V)"), std::string::npos) << read.error().message;
}

// ---- PFM -------------------------------------------------------------------------------------

TEST(ImageIo, PfmRoundTripIsExact) {
    const fs::path dir = himalaya::test::output_dir();
    for (uint32_t channels : {1u, 3u}) {
        const fs::path path = dir / ("image" + std::to_string(channels) + ".pfm");
        const HostImage image = pattern(4, 3, channels);
        ASSERT_TRUE(write_image(path, image));
        const std::string bytes = get(path);
        EXPECT_EQ(bytes.substr(0, 12), std::string(channels == 3 ? "PF" : "Pf") + "\n4 3\n-1.0\n");
        auto read = read_image(path);
        ASSERT_TRUE(read) << read.error().message;
        expect_same(image, *read);
    }
}

TEST(ImageIo, PfmStoresRowsBottomToTop) {
    const fs::path path = himalaya::test::output_dir() / "rows.pfm";
    std::string bytes = "Pf\n1 2\n-1.0\n";
    for (float v : {1.0f, 2.0f}) bytes.append(reinterpret_cast<const char*>(&v), 4);  // first stored row = bottom
    put(path, bytes);
    auto read = read_image(path);
    ASSERT_TRUE(read) << read.error().message;
    EXPECT_EQ(read->at(0, 0, 0), 2.0f);
    EXPECT_EQ(read->at(0, 1, 0), 1.0f);
}

TEST(ImageIo, PfmBigEndianFileIsRead) {
    const fs::path path = himalaya::test::output_dir() / "big.pfm";
    const std::vector<float> values{0.5f, -2.0f, 3.25f, 1e-3f, 100.0f, 7.0f};  // 2x1 RGB
    std::string bytes = "PF\n2 1\n1.0\n";
    for (float v : values) {
        uint32_t bits;
        std::memcpy(&bits, &v, 4);
        for (int shift = 24; shift >= 0; shift -= 8) bytes.push_back(char((bits >> shift) & 0xffu));
    }
    put(path, bytes);
    auto read = read_image(path);
    ASSERT_TRUE(read) << read.error().message;
    EXPECT_EQ(read->channels, 3u);
    EXPECT_EQ(read->pixels, values);
}

TEST(ImageIo, PfmRejectsFourChannelImages) {
    const fs::path dir = himalaya::test::output_dir();
    const Status status = write_image(dir / "rgba.pfm", pattern(2, 2, 4));
    ASSERT_FALSE(status);
    expect_error(status.error(), ErrorCode::kInvalidArgument, dir / "rgba.pfm");
    EXPECT_EQ(entry_count(dir), 0u);
}

TEST(ImageIo, PfmBadHeadersAreFormatErrors) {
    const fs::path dir = himalaya::test::output_dir();
    const std::vector<std::pair<std::string, std::string>> cases{
        {"magic", pfm_bytes("P6\n2 2\n-1.0\n", 12)},
        {"width_text", pfm_bytes("PF\nabc 2\n-1.0\n", 12)},
        {"height_negative", pfm_bytes("PF\n2 -2\n-1.0\n", 12)},
        {"zero_width", pfm_bytes("PF\n0 2\n-1.0\n", 12)},
        {"zero_height", pfm_bytes("Pf\n2 0\n-1.0\n", 12)},
        {"overflowing", pfm_bytes("PF\n99999999999999999999 2\n-1.0\n", 12)},
        {"huge", pfm_bytes("PF\n1000000 1000000\n-1.0\n", 12)},
        {"scale_text", pfm_bytes("PF\n2 2\nbig\n", 12)},
        {"scale_zero", pfm_bytes("PF\n2 2\n0.0\n", 12)},
        {"scale_nan", pfm_bytes("PF\n2 2\nnan\n", 12)},
        {"no_scale", "PF\n2 2"},
    };
    for (const auto& [name, bytes] : cases) {
        const fs::path path = dir / (name + ".pfm");
        put(path, bytes);
        auto read = read_image(path);
        ASSERT_FALSE(read) << name;
        SCOPED_TRACE(name);
        expect_error(read.error(), ErrorCode::kFormatError, path);
    }
}

TEST(ImageIo, TruncatedPfmIsAFormatError) {
    const fs::path path = himalaya::test::output_dir() / "short.pfm";
    put(path, pfm_bytes("PF\n4 4\n-1.0\n", 4 * 4 * 3 - 1));
    auto read = read_image(path);
    ASSERT_FALSE(read);
    expect_error(read.error(), ErrorCode::kFormatError, path);
    EXPECT_NE(read.error().message.find("truncated"), std::string::npos) << read.error().message;
}

// ---- PNG -------------------------------------------------------------------------------------

TEST(ImageIo, PngRoundTripIsExact) {
    const fs::path dir = himalaya::test::output_dir();
    for (uint32_t channels : {1u, 3u, 4u}) {
        const fs::path path = dir / ("image" + std::to_string(channels) + ".png");
        const HostImage image = unorm8_pattern(7, 5, channels);
        ASSERT_TRUE(write_image(path, image));
        auto read = read_image(path);
        ASSERT_TRUE(read) << read.error().message;
        expect_same(image, *read);
    }
}

TEST(ImageIo, PngWriteClampsRoundsAndZeroesNaN) {
    const fs::path path = himalaya::test::output_dir() / "clamp.png";
    HostImage image(2, 1, 3);
    image.pixels = {-1.0f,
                    std::numeric_limits<float>::quiet_NaN(),
                    2.0f,
                    0.5f,
                    1.0f / 255.0f * 0.49f,
                    std::numeric_limits<float>::infinity()};
    ASSERT_TRUE(write_image(path, image));
    auto read = read_image(path);
    ASSERT_TRUE(read) << read.error().message;
    const std::vector<float> expected{0.0f, 0.0f, 1.0f, 128.0f / 255.0f, 0.0f, 1.0f};
    EXPECT_EQ(read->pixels, expected);
}

TEST(ImageIo, PngRgba8WritesRawBytesWithStride) {
    const fs::path path = himalaya::test::output_dir() / "raw.png";
    const uint32_t w = 3;
    const uint32_t h = 2;
    const size_t stride = 16;  // 12 bytes of pixels + 4 of padding
    std::vector<uint8_t> bytes(stride * h, 0xee);
    for (uint32_t y = 0; y < h; ++y)
        for (uint32_t i = 0; i < w * 4; ++i) bytes[y * stride + i] = uint8_t(y * 100 + i * 7);
    ASSERT_TRUE(write_png_rgba8(path, w, h, bytes.data(), stride));
    auto read = read_image(path);
    ASSERT_TRUE(read) << read.error().message;
    ASSERT_EQ(read->channels, 4u);
    for (uint32_t y = 0; y < h; ++y)
        for (uint32_t i = 0; i < w * 4; ++i)
            ASSERT_EQ(read->pixels[y * w * 4 + i], float(bytes[y * stride + i]) / 255.0f);

    EXPECT_FALSE(write_png_rgba8(path, w, h, bytes.data(), 11));
    EXPECT_FALSE(write_png_rgba8(path, 0, h, bytes.data(), stride));
    EXPECT_FALSE(write_png_rgba8(path, w, h, nullptr, stride));
}

TEST(ImageIo, PngReads16BitPaletteAndGrayAlpha) {
    const fs::path dir = himalaya::test::output_dir();
    {  // 16-bit RGB
        png_image png{};
        png.version = PNG_IMAGE_VERSION;
        png.width = 2;
        png.height = 1;
        png.format = PNG_FORMAT_LINEAR_RGB;
        const std::vector<uint16_t> data{0, 1, 65535, 32768, 12345, 54321};
        ASSERT_TRUE(png_image_write_to_file(&png, (dir / "deep.png").c_str(), 0, data.data(), 0, nullptr));
        auto read = read_image(dir / "deep.png");
        ASSERT_TRUE(read) << read.error().message;
        ASSERT_EQ(read->channels, 3u);
        for (size_t i = 0; i < data.size(); ++i) EXPECT_FLOAT_EQ(read->pixels[i], float(data[i]) / 65535.0f);
    }
    {  // palette with transparency
        png_image png{};
        png.version = PNG_IMAGE_VERSION;
        png.width = 2;
        png.height = 1;
        png.format = PNG_FORMAT_RGBA_COLORMAP;
        png.colormap_entries = 2;
        const std::vector<uint8_t> colormap{255, 0, 0, 255, 0, 51, 0, 102};
        const std::vector<uint8_t> indices{1, 0};
        ASSERT_TRUE(
            png_image_write_to_file(&png, (dir / "palette.png").c_str(), 0, indices.data(), 0, colormap.data()));
        auto read = read_image(dir / "palette.png");
        ASSERT_TRUE(read) << read.error().message;
        ASSERT_EQ(read->channels, 4u);
        const std::vector<float> expected{0.0f, 0.2f, 0.0f, 0.4f, 1.0f, 0.0f, 0.0f, 1.0f};
        for (size_t i = 0; i < expected.size(); ++i) EXPECT_FLOAT_EQ(read->pixels[i], expected[i]) << i;
    }
    {  // gray + alpha widens to RGBA
        png_image png{};
        png.version = PNG_IMAGE_VERSION;
        png.width = 1;
        png.height = 1;
        png.format = PNG_FORMAT_GA;
        const std::vector<uint8_t> data{51, 255};
        ASSERT_TRUE(png_image_write_to_file(&png, (dir / "ga.png").c_str(), 0, data.data(), 0, nullptr));
        auto read = read_image(dir / "ga.png");
        ASSERT_TRUE(read) << read.error().message;
        EXPECT_EQ(read->pixels, (std::vector<float>{0.2f, 0.2f, 0.2f, 1.0f}));
    }
}

// ---- bad input -------------------------------------------------------------------------------

TEST(ImageIo, MissingFileIsNotFound) {
    const fs::path dir = himalaya::test::output_dir();
    for (const char* name : {"x.exr", "x.pfm", "x.png"}) {
        const fs::path path = dir / name;
        auto read = read_image(path);
        ASSERT_FALSE(read);
        EXPECT_EQ(read.error().code, ErrorCode::kNotFound);
        EXPECT_EQ(read.error().message, "cannot open '" + path.string() + "': No such file or directory");
    }
    auto info = read_exr_info(dir / "x.exr");
    ASSERT_FALSE(info);
    EXPECT_EQ(info.error().code, ErrorCode::kNotFound);
}

TEST(ImageIo, TruncatedExrIsAFormatError) {
    const fs::path dir = himalaya::test::output_dir();
    const fs::path whole = dir / "whole.exr";
    ASSERT_TRUE(write_image(whole, pattern(64, 64, 4)));
    const std::string bytes = get(whole);
    for (size_t keep : {size_t(4), size_t(40), bytes.size() / 2, bytes.size() - 1}) {
        const fs::path path = dir / ("cut" + std::to_string(keep) + ".exr");
        put(path, bytes.substr(0, keep));
        auto read = read_image(path);
        ASSERT_FALSE(read) << keep;
        SCOPED_TRACE(keep);
        expect_error(read.error(), ErrorCode::kFormatError, path);
    }
}

TEST(ImageIo, TruncatedPngIsAFormatError) {
    const fs::path dir = himalaya::test::output_dir();
    const fs::path whole = dir / "whole.png";
    ASSERT_TRUE(write_image(whole, unorm8_pattern(32, 32, 3)));
    const std::string bytes = get(whole);
    for (size_t keep : {size_t(8), size_t(20), bytes.size() / 2}) {
        const fs::path path = dir / ("cut" + std::to_string(keep) + ".png");
        put(path, bytes.substr(0, keep));
        auto read = read_image(path);
        ASSERT_FALSE(read) << keep;
        SCOPED_TRACE(keep);
        expect_error(read.error(), ErrorCode::kFormatError, path);
    }
}

TEST(ImageIo, TextFilesWithImageExtensionsAreFormatErrors) {
    const fs::path dir = himalaya::test::output_dir();
    for (const char* name : {"notes.exr", "notes.pfm", "notes.png", "empty.exr"}) {
        const fs::path path = dir / name;
        put(path, std::string(name).rfind("empty", 0) == 0 ? "" : "This is a text file, not an image.\n");
        auto read = read_image(path);
        ASSERT_FALSE(read) << name;
        SCOPED_TRACE(name);
        expect_error(read.error(), ErrorCode::kFormatError, path);
    }
    auto info = read_exr_info(dir / "notes.exr");
    ASSERT_FALSE(info);
    expect_error(info.error(), ErrorCode::kFormatError, dir / "notes.exr");
}

TEST(ImageIo, UnsupportedExtensionIsAnInvalidArgument) {
    const fs::path dir = himalaya::test::output_dir();
    for (const char* name : {"image.tga", "image"}) {
        const fs::path path = dir / name;
        auto read = read_image(path);
        ASSERT_FALSE(read);
        expect_error(read.error(), ErrorCode::kInvalidArgument, path);
        const Status status = write_image(path, pattern(1, 1, 3));
        ASSERT_FALSE(status);
        expect_error(status.error(), ErrorCode::kInvalidArgument, path);
    }
    EXPECT_EQ(entry_count(dir), 0u);
}

TEST(ImageIo, WritingABadImageIsAnInvalidArgument) {
    const fs::path dir = himalaya::test::output_dir();
    const fs::path path = dir / "bad.exr";
    put(path, "precious");
    HostImage wrong_size = pattern(2, 2, 3);
    wrong_size.pixels.pop_back();
    const std::vector<HostImage> bad{HostImage(), HostImage(0, 4, 3), pattern(2, 2, 2), wrong_size};
    for (const HostImage& image : bad) {
        for (const char* name : {"bad.exr", "bad.pfm", "bad.png"}) {
            const Status status = write_image(dir / name, image);
            ASSERT_FALSE(status);
            expect_error(status.error(), ErrorCode::kInvalidArgument, dir / name);
        }
    }
    EXPECT_EQ(get(path), "precious");
    EXPECT_EQ(entry_count(dir), 1u);
}

TEST(ImageIo, WritingIntoAMissingFolderIsNotFound) {
    const fs::path path = himalaya::test::output_dir() / "missing" / "out.png";
    const Status status = write_image(path, unorm8_pattern(2, 2, 3));
    ASSERT_FALSE(status);
    EXPECT_EQ(status.error().code, ErrorCode::kNotFound);
}

TEST(ImageIo, WritingReplacesAnExistingFileAndLeavesNoTemp) {
    const fs::path dir = himalaya::test::output_dir();
    for (const char* name : {"out.exr", "out.pfm", "out.png"}) {
        put(dir / name, "old contents");
        ASSERT_TRUE(write_image(dir / name, unorm8_pattern(3, 2, 3)));
        auto read = read_image(dir / name);
        ASSERT_TRUE(read) << read.error().message;
        expect_same(unorm8_pattern(3, 2, 3), *read);
    }
    EXPECT_EQ(entry_count(dir), 3u);
}

TEST(ImageIo, ReadsRadianceHdrFlatAndRunLengthEncoded) {
    const auto dir = himalaya::test::output_dir();
    // RGBE (128, 64, 32, e=129): mantissa × 2^(e - 136) with the +0.5 centre: 1.0039, 0.5039, 0.2539.
    auto write = [&](const std::filesystem::path& path, uint32_t w, uint32_t h, bool rle) {
        std::ofstream out(path, std::ios::binary);
        out << "#?RADIANCE\n# test\nFORMAT=32-bit_rle_rgbe\nEXPOSURE=1.0\n\n-Y " << h << " +X " << w << "\n";
        for (uint32_t y = 0; y < h; ++y) {
            if (!rle) {
                for (uint32_t x = 0; x < w; ++x) out << char(128) << char(64) << char(32) << char(129);
                continue;
            }
            out << char(2) << char(2) << char(w >> 8) << char(w & 0xff);
            const unsigned char values[4] = {128, 64, 32, 129};
            for (unsigned char v : values) {  // one run for the whole row, per channel
                out << char(128 + w) << char(v);
            }
        }
    };
    write(dir / "flat.hdr", 4, 3, false);
    write(dir / "rle.hdr", 16, 2, true);
    for (const char* name : {"flat.hdr", "rle.hdr"}) {
        auto img = himalaya::io::read_image(dir / name);
        ASSERT_TRUE(img) << img.error().message;
        EXPECT_EQ(img->channels, 3u);
        EXPECT_NEAR(img->at(1, 1, 0), 128.5f / 128.0f, 1e-6f) << name;
        EXPECT_NEAR(img->at(1, 1, 1), 64.5f / 128.0f, 1e-6f) << name;
        EXPECT_NEAR(img->at(1, 1, 2), 32.5f / 128.0f, 1e-6f) << name;
    }
    std::ofstream(dir / "notradiance.hdr") << "P6\n";
    auto bad = himalaya::io::read_image(dir / "notradiance.hdr");
    ASSERT_FALSE(bad);
    EXPECT_NE(bad.error().message.find("not a Radiance HDR file"), std::string::npos) << bad.error().message;
    EXPECT_FALSE(himalaya::io::write_image(dir / "out.hdr", himalaya::base::HostImage(2, 2, 3)));
}

// Inputs the EXR fuzzer found (tests/fuzz/corpus/exr/regression-*): OpenEXR's C++ reader accepted
// their headers and allocated 1.7-1.9 GB for an attribute or a pixel block the 329- and 490-byte
// files claim (13 s each under ASan). OpenEXRCore's stricter parse refuses them first.
TEST(ImageIo, ExrFuzzFindingsAreRefusedBeforeAllocating) {
    const fs::path corpus = fs::path(HIMALAYA_SOURCE_DIR) / "tests" / "fuzz" / "corpus" / "exr";
    for (const char* name : {"regression-huge-chunk.exr", "regression-huge-attribute.exr"}) {
        SCOPED_TRACE(name);
        const fs::path path = corpus / name;
        ASSERT_TRUE(fs::exists(path));
        auto read = read_image(path);
        ASSERT_FALSE(read);
        expect_error(read.error(), ErrorCode::kFormatError, path);
        EXPECT_NE(read.error().message.find("bad OpenEXR header"), std::string::npos) << read.error().message;
        EXPECT_FALSE(himalaya::io::read_exr_info(path));
        EXPECT_FALSE(himalaya::io::read_denoise_inputs(path));
    }
}
