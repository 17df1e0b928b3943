// End-to-end tests of the real `himalaya` binary under hostile input (issue 14): files that would
// cost far more than their size, files that are not files, scenes reaching outside their folder,
// outputs that must appear all together or not at all, silent passes that must fail, names with
// terminal escape sequences, and the messages users read. Every command runs under `timeout`, so
// a regression that blocks (a FIFO read) fails instead of hanging the suite.
// docs/reliability.md lists each case with its test.
#include <himalaya/base/host_image.h>
#include <himalaya/denoise/unet/tza.h>
#include <himalaya/denoise/unet/unet_synthetic.h>
#include <himalaya/io/image_io.h>

#include "support/test_paths.h"

#include <gtest/gtest.h>

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfOutputFile.h>
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using himalaya::test::himalaya_binary;
using himalaya::test::output_dir;
using himalaya::test::run_command;

namespace {

struct CommandResult {
    int code = -1;
    std::string output;
    double seconds = 0.0;
};

// Runs the binary with `args` (prefixed by `env`, e.g. "HIMALAYA_MAX_FILE_BYTES=100"), at most 60 s.
CommandResult run_himalaya(const std::string& args, const std::string& env = "") {
    CommandResult r;
    const auto start = std::chrono::steady_clock::now();
    r.code = run_command(env + (env.empty() ? "" : " ") + "timeout 60 " + himalaya_binary().string() + " " + args,
                         &r.output);
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return r;
}

std::string last_line(const std::string& text) {
    std::string t = text;
    while (!t.empty() && t.back() == '\n') t.pop_back();
    const size_t nl = t.rfind('\n');
    return nl == std::string::npos ? t : t.substr(nl + 1);
}

// A clean refusal: exit 2 (bad input) unless `code` says otherwise, one "himalaya: " line holding
// `needle`, no crash, no timeout, and `must_not_exist` absent.
void expect_refused(const CommandResult& r, const std::string& needle, const fs::path& must_not_exist = {},
                    int code = 2) {
    EXPECT_EQ(r.code, code) << r.output;
    EXPECT_EQ(last_line(r.output).rfind("himalaya: ", 0), 0u) << r.output;
    EXPECT_NE(last_line(r.output).find(needle), std::string::npos) << "wanted '" << needle << "' in: " << r.output;
    EXPECT_EQ(r.output.find('\x1b'), std::string::npos) << "raw escape character in the output";
    if (!must_not_exist.empty()) {
        EXPECT_FALSE(fs::exists(must_not_exist)) << must_not_exist;
    }
}

std::vector<std::string> entries(const fs::path& dir) {
    std::vector<std::string> names;
    for (const auto& entry : fs::directory_iterator(dir)) names.push_back(entry.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
}

void put(const fs::path& path, const std::string& bytes) {
    std::ofstream(path, std::ios::binary) << bytes;
}

std::string base64(const std::string& bytes) {
    static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    for (size_t i = 0; i < bytes.size(); i += 3) {
        uint32_t v = uint32_t(uint8_t(bytes[i])) << 16;
        if (i + 1 < bytes.size()) v |= uint32_t(uint8_t(bytes[i + 1])) << 8;
        if (i + 2 < bytes.size()) v |= uint32_t(uint8_t(bytes[i + 2]));
        out += kAlphabet[(v >> 18) & 63];
        out += kAlphabet[(v >> 12) & 63];
        out += i + 1 < bytes.size() ? kAlphabet[(v >> 6) & 63] : '=';
        out += i + 2 < bytes.size() ? kAlphabet[v & 63] : '=';
    }
    return out;
}

// One triangle's positions (3 x VEC3 float, 36 bytes).
std::string triangle_bytes() {
    const float p[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    return std::string(reinterpret_cast<const char*>(p), sizeof(p));
}

// A one-triangle glTF: `buffer_uri` for its 36-byte buffer, `view_extra` spliced into its buffer
// view, `image_uri` (when set) as the base-colour texture's image.
std::string triangle_gltf(const std::string& buffer_uri, const std::string& view_extra = "",
                          const std::string& image_uri = "") {
    std::string material;
    if (!image_uri.empty()) {
        material = R"(,"materials":[{"pbrMetallicRoughness":{"baseColorTexture":{"index":0}}}],)"
                   R"("textures":[{"source":0}],"images":[{"uri":")" +
                   image_uri + R"("}])";
    }
    return R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],)"
           R"("meshes":[{"primitives":[{"attributes":{"POSITION":0})" +
           std::string(image_uri.empty() ? "" : R"(,"material":0)") + R"(}]}],"buffers":[{"byteLength":36,"uri":")" +
           buffer_uri + R"("}],"bufferViews":[{"buffer":0,"byteLength":36)" + view_extra +
           R"(}],"accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",)"
           R"("min":[0,0,0],"max":[1,1,0]}])" +
           material + "}";
}

std::string data_uri() {
    return "data:application/octet-stream;base64," + base64(triangle_bytes());
}

std::string render_scene(const fs::path& scene, const fs::path& out, const std::string& flags = "") {
    return "render --scene " + scene.string() + " --width 16 --height 16 --spp 1 --denoise off -q " + flags + " -o " +
           out.string();
}

void write_image(const fs::path& path, uint32_t w, uint32_t h, float value) {
    ASSERT_TRUE(himalaya::io::write_image(path, himalaya::base::HostImage(w, h, 3, value)));
}

}  // namespace

// Not regular files: a FIFO would block the reader forever, /dev/zero never ends. Both are
// refused before they are opened, for images, weights and scenes.
TEST(Reliability, FifosAndDevicesAreRefusedNotRead) {
    const fs::path dir = output_dir();
    const fs::path out = dir / "o.exr";
    for (const char* name : {"fifo.pfm", "fifo.exr", "fifo.gltf"}) ASSERT_EQ(::mkfifo((dir / name).c_str(), 0600), 0);
    expect_refused(run_himalaya("denoise --color " + (dir / "fifo.pfm").string() + " -o " + out.string()), "FIFO", out);
    expect_refused(run_himalaya("tonemap " + (dir / "fifo.exr").string() + " -o " + (dir / "o.png").string()), "FIFO",
                   dir / "o.png");
    expect_refused(run_himalaya(render_scene(dir / "fifo.gltf", dir / "o.png")), "FIFO", dir / "o.png");
    write_image(dir / "a.exr", 8, 8, 0.5f);
    expect_refused(run_himalaya("denoise --color " + (dir / "a.exr").string() +
                                " --denoiser unet --weights /dev/zero -o " + out.string()),
                   "character device", out);
}

// Size limits against the file's real size, before allocating: an EXR header claiming
// 16384x16384 with no pixel data behind it (8 KB) is refused at once, not after gigabytes.
TEST(Reliability, ImageHeadersClaimingMoreThanTheFileHoldsAreRefused) {
    const fs::path dir = output_dir();
    const fs::path exr = dir / "huge.exr";
    {
        Imf::Header header(16384, 16384);
        for (const char* c : {"R", "G", "B"}) header.channels().insert(c, Imf::Channel(Imf::HALF));
        Imf::OutputFile file(exr.c_str(), header);  // no pixels written: only the header and offsets
    }
    ASSERT_LT(fs::file_size(exr), 200u * 1024);
    const CommandResult r = run_himalaya("tonemap " + exr.string() + " -o " + (dir / "o.png").string());
    expect_refused(r, "pixels per byte", dir / "o.png");
    EXPECT_LT(r.seconds, 20.0);
    // The limits are policy, set from the environment: a pixel limit below the size refuses it by
    // that limit instead.
    const CommandResult raised =
        run_himalaya("tonemap " + exr.string() + " -o " + (dir / "o.png").string(), "HIMALAYA_MAX_IMAGE_PIXELS=1000");
    expect_refused(raised, "HIMALAYA_MAX_IMAGE_PIXELS", dir / "o.png");
}

TEST(Reliability, FileSizeLimitAndBadLimitValues) {
    const fs::path dir = output_dir();
    write_image(dir / "a.pfm", 16, 16, 0.5f);
    expect_refused(run_himalaya("denoise --color " + (dir / "a.pfm").string() + " -o " + (dir / "o.exr").string(),
                                "HIMALAYA_MAX_FILE_BYTES=100"),
                   "more than the limit of 100", dir / "o.exr");
    expect_refused(run_himalaya("denoise --color " + (dir / "a.pfm").string() + " -o " + (dir / "o.exr").string(),
                                "HIMALAYA_MAX_FILE_BYTES=lots"),
                   "HIMALAYA_MAX_FILE_BYTES must be a positive integer", dir / "o.exr");
    ASSERT_EQ(run_himalaya("denoise --color " + (dir / "a.pfm").string() + " -o " + (dir / "o.exr").string(),
                           "HIMALAYA_MAX_FILE_BYTES=100000")
                  .code,
              0);
}

// glTF: a 300-byte file whose accessor has no buffer view and 30,000,000 elements took 72 s and
// 7.35 GB; now the accessor count limit refuses it at once. A negative byteOffset (which tinygltf
// reads as 0) is refused.
TEST(Reliability, GltfAccessorCountsAndOffsetsAreChecked) {
    const fs::path dir = output_dir();
    put(dir / "count.gltf", R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],)"
                            R"("meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],)"
                            R"("accessors":[{"componentType":5126,"count":30000000,"type":"VEC3"}]})");
    const CommandResult r = run_himalaya(render_scene(dir / "count.gltf", dir / "o.png"));
    expect_refused(r, "HIMALAYA_MAX_ACCESSOR_COUNT", dir / "o.png");
    EXPECT_LT(r.seconds, 20.0);
    put(dir / "offset.gltf", triangle_gltf(data_uri(), R"(,"byteOffset":-16)"));
    expect_refused(run_himalaya(render_scene(dir / "offset.gltf", dir / "o.png")),
                   "bufferViews[0].byteOffset is -16, not an integer >= 0", dir / "o.png");
    // The same file with a valid offset renders (the test's scene itself is fine).
    put(dir / "ok.gltf", triangle_gltf(data_uri(), R"(,"byteOffset":0)"));
    const CommandResult ok = run_himalaya(render_scene(dir / "ok.gltf", dir / "o.png"));
    EXPECT_EQ(ok.code, 0) << ok.output;
}

// Buffer and image URIs resolve inside the scene's folder; absolute paths and "../" need
// --allow-absolute-paths (and then still only regular files are read).
TEST(Reliability, GltfUrisStayInsideTheSceneFolderUnlessAllowed) {
    const fs::path dir = output_dir();
    const fs::path scenes = dir / "scenes";
    fs::create_directories(scenes);
    put(dir / "outside.bin", triangle_bytes());
    put(scenes / "inside.bin", triangle_bytes());
    ASSERT_TRUE(himalaya::io::write_image(dir / "outside.png", himalaya::base::HostImage(4, 4, 3, 0.5f)));
    const fs::path out = dir / "o.png";

    put(scenes / "buffer_out.gltf", triangle_gltf("../outside.bin"));
    expect_refused(run_himalaya(render_scene(scenes / "buffer_out.gltf", out)), "outside the scene's folder", out);
    const CommandResult allowed = run_himalaya(render_scene(scenes / "buffer_out.gltf", out, "--allow-absolute-paths"));
    EXPECT_EQ(allowed.code, 0) << allowed.output;
    fs::remove(out);

    put(scenes / "buffer_in.gltf", triangle_gltf("inside.bin"));
    const CommandResult inside = run_himalaya(render_scene(scenes / "buffer_in.gltf", out));
    EXPECT_EQ(inside.code, 0) << inside.output;
    fs::remove(out);

    put(scenes / "image_abs.gltf", triangle_gltf(data_uri(), "", (dir / "outside.png").string()));
    expect_refused(run_himalaya(render_scene(scenes / "image_abs.gltf", out)), "outside the scene's folder", out);
    const CommandResult image_allowed =
        run_himalaya(render_scene(scenes / "image_abs.gltf", out, "--allow-absolute-paths"));
    EXPECT_EQ(image_allowed.code, 0) << image_allowed.output;
    fs::remove(out);

    put(scenes / "image_zero.gltf", triangle_gltf(data_uri(), "", "/dev/zero"));
    expect_refused(run_himalaya(render_scene(scenes / "image_zero.gltf", out)), "outside the scene's folder", out);
    expect_refused(run_himalaya(render_scene(scenes / "image_zero.gltf", out, "--allow-absolute-paths")),
                   "character device", out);
}

// render's outputs (main + AOVs) appear together after every check passed, or not at all.
TEST(Reliability, RenderOutputsAreAllOrNothing) {
    const fs::path dir = output_dir();
    const fs::path aov = dir / "aov";
    fs::create_directories(aov);
    const fs::path out = dir / "x.png";
    // --aov with the raster path was refused only after x.png had been written.
    expect_refused(
        run_himalaya("render --mode raster --width 16 --height 16 --aov " + aov.string() + " -o " + out.string()),
        "--aov needs --mode pt", out);
    // A failing AOV write (its name is taken by a folder) leaves neither the main output nor the
    // AOVs written before it, nor any temporary file.
    fs::create_directories(aov / "normal.exr");
    expect_refused(run_himalaya("render --width 16 --height 16 --spp 1 --denoise off --aov " + aov.string() + " -o " +
                                out.string()),
                   "it is a folder", out);
    EXPECT_EQ(entries(aov), std::vector<std::string>{"normal.exr"});
    EXPECT_EQ(entries(dir), std::vector<std::string>{"aov"});
    // Once the way is clear, all seven files appear.
    fs::remove(aov / "normal.exr");
    const CommandResult ok = run_himalaya("render --width 16 --height 16 --spp 1 --denoise off -q --aov " +
                                          aov.string() + " -o " + out.string());
    ASSERT_EQ(ok.code, 0) << ok.output;
    EXPECT_EQ(entries(aov).size(), 6u);
    EXPECT_EQ(entries(dir), (std::vector<std::string>{"aov", "x.png"}));
}

// Values that used to pass silently are refused: --ev nan/inf, --width without --height, a bench
// that timed nothing.
TEST(Reliability, SilentPassesNowFail) {
    const fs::path dir = output_dir();
    write_image(dir / "a.exr", 8, 8, 0.5f);
    for (const char* ev : {"nan", "inf", "-inf"}) {
        expect_refused(run_himalaya("render --width 8 --height 8 --spp 1 --ev " + std::string(ev) + " -o " +
                                    (dir / "o.png").string()),
                       "--ev must be finite", dir / "o.png");
        expect_refused(run_himalaya("denoise --color " + (dir / "a.exr").string() + " --ev " + ev + " -o " +
                                    (dir / "o.exr").string()),
                       "--ev must be finite", dir / "o.exr");
        expect_refused(
            run_himalaya("tonemap " + (dir / "a.exr").string() + " --ev " + ev + " -o " + (dir / "o.png").string()),
            "--ev must be finite", dir / "o.png");
        const CommandResult view = run_himalaya("view --frames 1 --ev " + std::string(ev));
        EXPECT_NE(view.code, 0) << view.output;
        EXPECT_NE(last_line(view.output).find("himalaya: "), std::string::npos) << view.output;
    }
    // One of --width / --height alone (render and view kept their default size for the other).
    expect_refused(run_himalaya("render --width 16 --spp 1 -o " + (dir / "o.png").string()),
                   "--width and --height go together", dir / "o.png");
    expect_refused(run_himalaya("render --height 16 --spp 1 -o " + (dir / "o.png").string()),
                   "--width and --height go together", dir / "o.png");
    expect_refused(run_himalaya("view --frames 1 --width 64"), "--width and --height go together");
    expect_refused(run_himalaya("view --frames 1 --height 64"), "--width and --height go together");
    ASSERT_EQ(run_himalaya("render --width 16 --height 8 --spp 1 -o " + (dir / "o.png").string()).code, 0);
    EXPECT_TRUE(fs::exists(dir / "o.png"));
    fs::remove(dir / "o.png");
    expect_refused(run_himalaya("bench frame --width 32 --frames 1"), "--width and --height go together");
    expect_refused(run_himalaya("bench denoise --height 32"), "--width and --height go together");
    // Every backend skipped (unet with weights that do not exist; the shipped ones are found
    // otherwise): nothing timed is a failure.
    const CommandResult skipped =
        run_himalaya("bench denoise --width 16 --height 16 --denoiser unet --weights " + (dir / "none.tza").string());
    expect_refused(skipped, "every backend was skipped (unet)");
}

// `render --denoiser unet` with weights for colour only (the renderer gives colour, albedo and
// normal) fails before rendering, not after.
TEST(Reliability, RenderRefusesWeightsForOtherInputsBeforeRendering) {
    const fs::path dir = output_dir();
    ASSERT_TRUE(himalaya::denoise::write_synthetic_unet_weights(dir / "w3.tza", "unet_small", 3, 1));
    const CommandResult r = run_himalaya("render --denoiser unet --weights " + (dir / "w3.tza").string() +
                                         " --width 256 --height 256 --spp 64 -o " + (dir / "o.png").string());
    expect_refused(r, "take 3 (color) input channels", dir / "o.png");
    EXPECT_EQ(r.output.find("rendering"), std::string::npos) << r.output;
}

// Finite but huge fp16 weights overflow to +Inf: an error, not an all-Inf image with exit 0.
TEST(Reliability, WeightsThatOverflowAreAnError) {
    const fs::path dir = output_dir();
    ASSERT_TRUE(himalaya::denoise::write_synthetic_unet_weights(dir / "w.tza", "unet_small", 3, 1));
    auto archive = himalaya::denoise::TzaArchive::load(dir / "w.tza");
    ASSERT_TRUE(archive) << archive.error().message;
    std::vector<std::vector<float>> values;
    std::vector<himalaya::denoise::TzaWriteTensor> tensors;
    for (const auto& t : archive->tensors()) values.emplace_back(t.element_count(), 60000.0f);
    for (size_t i = 0; i < archive->tensors().size(); ++i) {
        const auto& t = archive->tensors()[i];
        tensors.push_back({t.name, t.dims, t.layout, himalaya::denoise::TzaDtype::kFloat16, values[i]});
    }
    ASSERT_TRUE(himalaya::denoise::write_tza(dir / "huge.tza", tensors));
    write_image(dir / "a.exr", 16, 16, 0.5f);
    expect_refused(run_himalaya("denoise --color " + (dir / "a.exr").string() + " --denoiser unet --weights " +
                                (dir / "huge.tza").string() + " -o " + (dir / "o.exr").string()),
                   "non-finite", dir / "o.exr");
}

// Names read from files (EXR layers, tensors) reach the terminal without their escape sequences.
TEST(Reliability, EscapeSequencesInNamesAreNotEchoed) {
    const fs::path dir = output_dir();
    const fs::path exr = dir / "evil.exr";
    {
        Imf::Header header(4, 4);
        header.channels().insert("evil\x1b[2J.Q", Imf::Channel(Imf::FLOAT));
        header.channels().insert("other.Q", Imf::Channel(Imf::FLOAT));
        std::vector<float> q(16, 0.5f), o(16, 0.5f);
        Imf::FrameBuffer fb;
        fb.insert("evil\x1b[2J.Q", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(q.data()), 4, 16));
        fb.insert("other.Q", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(o.data()), 4, 16));
        Imf::OutputFile file(exr.c_str(), header);
        file.setFrameBuffer(fb);
        file.writePixels(4);
    }
    expect_refused(run_himalaya("tonemap " + exr.string() + " -o " + (dir / "o.png").string()), "'evil?[2J' (Q)",
                   dir / "o.png");

    const float one = 1.0f;
    const himalaya::denoise::TzaWriteTensor tensor{
        "name\x1b]0;owned\x07", {1}, "x", himalaya::denoise::TzaDtype::kFloat32, {&one, 1}};
    auto bytes = himalaya::denoise::encode_tza({&tensor, 1});
    ASSERT_TRUE(bytes);
    (*bytes)[bytes->size() - 9] = 0x1b;  // the data-type byte of the last (only) table entry
    put(dir / "evil.tza", std::string(bytes->begin(), bytes->end()));
    write_image(dir / "a.exr", 8, 8, 0.5f);
    expect_refused(run_himalaya("denoise --color " + (dir / "a.exr").string() + " --denoiser unet --weights " +
                                (dir / "evil.tza").string() + " -o " + (dir / "o.exr").string()),
                   "tensor 'name?]0;owned?' has unsupported data type '?'", dir / "o.exr");
}

// The messages of issue 14 §6.
TEST(Reliability, MessagesSayWhatIsWrong) {
    const fs::path dir = output_dir();
    expect_refused(run_himalaya("frobnicate"), "unknown subcommand 'frobnicate' (expected devices, render");
    expect_refused(run_himalaya("bench frob"),
                   "unknown subcommand 'frob' of 'bench' (expected tonemap, frame, denoise)");
    // Weights whose first layer has no output channel.
    const std::vector<float> none;
    const himalaya::denoise::TzaWriteTensor tensors[] = {
        {"enc_conv0.weight", {0, 9, 3, 3}, "oihw", himalaya::denoise::TzaDtype::kFloat16, none},
        {"enc_conv0.bias", {0}, "x", himalaya::denoise::TzaDtype::kFloat16, none}};
    ASSERT_TRUE(himalaya::denoise::write_tza(dir / "zero.tza", tensors));
    write_image(dir / "a.exr", 8, 8, 0.5f);
    const CommandResult zero =
        run_himalaya("denoise --color " + (dir / "a.exr").string() + " --denoiser unet --weights " +
                     (dir / "zero.tza").string() + " -o " + (dir / "o.exr").string());
    expect_refused(zero, "'enc_conv0.weight' has 0 output channels", dir / "o.exr");
    EXPECT_EQ(zero.output.find("(expected 0)"), std::string::npos) << zero.output;
    // A zero-padded PFM width is a width, not "too large".
    std::string pfm = "PF\n0008 0004\n-1.0\n";
    const std::vector<float> pixels(size_t(8) * 4 * 3, 0.25f);
    pfm.append(reinterpret_cast<const char*>(pixels.data()), pixels.size() * sizeof(float));
    put(dir / "padded.pfm", pfm);
    const CommandResult padded =
        run_himalaya("denoise --color " + (dir / "padded.pfm").string() + " -o " + (dir / "o.exr").string());
    EXPECT_EQ(padded.code, 0) << padded.output;
    // A truncated PNG texture: stb_image fails with an empty reason, which used to give
    // "cannot be decoded:  (used by ...".
    const std::string truncated_png("\x89PNG\r\n\x1a\n\0\0\0\x0dIHDR\0\0\0\x02\0\0\0\x02\x08", 25);
    put(dir / "texture.gltf", triangle_gltf(data_uri(), "", "data:image/png;base64," + base64(truncated_png)));
    const CommandResult texture = run_himalaya(render_scene(dir / "texture.gltf", dir / "o.png"));
    expect_refused(texture, "cannot be decoded: not a PNG or JPEG image stb_image can read", dir / "o.png");
    EXPECT_EQ(texture.output.find("decoded:  "), std::string::npos) << texture.output;
    // README: 3 for "no usable device", wherever --device stands.
    for (const std::string& args :
         {std::string("--device 99 devices"), std::string("devices --device 99"),
          "--device 99 tonemap " + (dir / "a.exr").string() + " -o " + (dir / "t.png").string()}) {
        const CommandResult r = run_himalaya(args);
        EXPECT_EQ(r.code, 3) << args << ": " << r.output;
    }
}

// Issue 14: a queue submission that loses the device (HIMALAYA_TEST_DEVICE_LOST_AT_SUBMIT, the
// rhi::ContextFaults seam), in the set-up (the first submission) or in the frame loop: one
// line naming it, exit 1 (a runtime failure), no output file, no hang.
TEST(Reliability, DeviceLostAtSubmitIsOneLineAndExit1) {
    const fs::path dir = output_dir();
    const std::string render = "render --width 16 --height 16 --spp 200 -o " + (dir / "o.png").string();
    for (const char* at : {"1", "30"}) {
        const CommandResult r = run_himalaya(render, std::string("HIMALAYA_TEST_DEVICE_LOST_AT_SUBMIT=") + at);
        expect_refused(r, "vkQueueSubmit2 failed: VK_ERROR_DEVICE_LOST", dir / "o.png", 1);
        std::string output = r.output;
        while (!output.empty() && output.back() == '\n') output.pop_back();
        EXPECT_EQ(output.find('\n'), std::string::npos) << "more than one line: " << r.output;
        EXPECT_LT(r.seconds, 30.0);
    }
    expect_refused(run_himalaya(render, "HIMALAYA_TEST_DEVICE_LOST_AT_SUBMIT=x"),
                   "HIMALAYA_TEST_DEVICE_LOST_AT_SUBMIT must be a positive integer", dir / "o.png");
}
