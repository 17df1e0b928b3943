// End-to-end tests of `himalaya view` under a private Xvfb server (lavapipe, validation on): scripted
// runs with a resize made by the test, screenshots compared with `himalaya render` of the same
// scene, mode, size and sample count, and the no-display message.
#include "support/test_paths.h"

#include <himalaya/io/image_io.h>

#include <gtest/gtest.h>

#include <unistd.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <fstream>
#include <thread>

namespace himalaya::test {
namespace {

// One Xvfb for the whole suite, on a display number it picks itself (-displayfd), so parallel
// test processes never collide.
class XvfbServer {
public:
    static XvfbServer& instance() {
        static XvfbServer server;
        return server;
    }
    [[nodiscard]] const std::string& display() const { return display_; }
    [[nodiscard]] const std::string& why_not() const { return why_not_; }

private:
    XvfbServer() {
        if (run_command("command -v Xvfb") != 0) {
            why_not_ = "Xvfb is not installed (Debian package xvfb)";
            return;
        }
        const std::filesystem::path dir = std::filesystem::path(HIMALAYA_TEST_OUTPUT_DIR) / "xvfb";
        std::filesystem::create_directories(dir);
        const std::filesystem::path display_file = dir / ("display." + std::to_string(getpid()));
        const std::filesystem::path pid_file = dir / ("pid." + std::to_string(getpid()));
        std::filesystem::remove(display_file);
        const std::string cmd = "Xvfb -displayfd 3 -screen 0 1024x768x24 -nolisten tcp 3>'" + display_file.string() +
                                "' >/dev/null 2>&1 & echo $! >'" + pid_file.string() + "'";
        if (run_command(cmd) != 0) {
            why_not_ = "cannot start Xvfb";
            return;
        }
        std::ifstream(pid_file) >> pid_;
        for (int i = 0; i < 100 && display_.empty(); ++i) {
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
            std::ifstream in(display_file);
            std::string number;
            if (in >> number && !number.empty()) display_ = ":" + number;
        }
        if (display_.empty()) why_not_ = "Xvfb did not report a display number";
    }
    ~XvfbServer() {
        if (pid_ > 0) kill(pid_, SIGTERM);
    }

    pid_t pid_ = 0;
    std::string display_;
    std::string why_not_;
};

std::string binary() {
    return "'" + himalaya_binary().string() + "'";
}

// Runs the viewer on the test's X server. --static-dither: the viewer's dither noise moves every
// frame by default; static, it is the noise of `render` (frame 0), so screenshots compare with it.
int run_view(const std::string& args, std::string* output) {
    return run_command("env -u WAYLAND_DISPLAY DISPLAY=" + XvfbServer::instance().display() + " " + binary() +
                           " --validation view --static-dither " + args,
                       output);
}

double mean_abs_diff(const base::HostImage& a, const base::HostImage& b) {
    double sum = 0.0;
    size_t n = 0;
    for (uint32_t y = 0; y < a.height; ++y) {
        for (uint32_t x = 0; x < a.width; ++x) {
            for (uint32_t c = 0; c < 3; ++c) {
                sum += std::abs(double(a.at(x, y, c)) - double(b.at(x, y, c)));
                ++n;
            }
        }
    }
    return n ? sum / double(n) : 0.0;
}

// Renders `common` at `size` with `himalaya render` and compares with the viewer's screenshot.
void expect_matches_render(const std::filesystem::path& shot, const std::string& common, uint32_t width,
                           uint32_t height, double tolerance, const std::filesystem::path& dir) {
    const std::filesystem::path ref = dir / "render.png";
    std::string out;
    ASSERT_EQ(run_command(binary() + " render " + common + " --width " + std::to_string(width) + " --height " +
                              std::to_string(height) + " -q -o '" + ref.string() + "'",
                          &out),
              0)
        << out;
    auto a = io::read_image(shot);
    auto b = io::read_image(ref);
    ASSERT_TRUE(a) << a.error().message;
    ASSERT_TRUE(b) << b.error().message;
    ASSERT_EQ(a->width, width);
    ASSERT_EQ(a->height, height);
    ASSERT_EQ(b->width, width);
    ASSERT_EQ(b->height, height);
    EXPECT_LE(mean_abs_diff(*a, *b), tolerance) << "viewer " << shot << " vs render " << ref;
}

class ViewerTest : public ::testing::Test {
protected:
    void SetUp() override {
        if (himalaya_binary().empty()) GTEST_SKIP() << "the himalaya binary is not built";
        if (XvfbServer::instance().display().empty()) GTEST_SKIP() << XvfbServer::instance().why_not();
    }
};

TEST_F(ViewerTest, PathTracedScreenshotAfterResizeMatchesRender) {
    const auto dir = output_dir();
    const std::filesystem::path shot = dir / "view.png";
    const std::string common = "--scene cornell --mode pt --spp 8 --denoise off";
    std::string out;
    ASSERT_EQ(run_view(common + " --width 128 --height 96 --test-resize 160x120@3 --frames 0 --no-ui --screenshot '" +
                           shot.string() + "'",
                       &out),
              0)
        << out;
    EXPECT_EQ(out.find("validation"), std::string::npos) << out;
    expect_matches_render(shot, common, 160, 120, 1e-3, dir);
}

TEST_F(ViewerTest, PanelAndDenoiserRunValidationClean) {
    // The panel is drawn (it never appears in screenshots); the final denoise is waited for.
    const auto dir = output_dir();
    const std::filesystem::path shot = dir / "view.png";
    const std::string common = "--scene cornell --mode pt --spp 8 --denoise on --denoiser atrous";
    std::string out;
    ASSERT_EQ(run_view(common + " --width 128 --height 96 --present-mode mailbox --frames 0 --screenshot '" +
                           shot.string() + "'",
                       &out),
              0)
        << out;
    EXPECT_EQ(out.find("validation"), std::string::npos) << out;
    expect_matches_render(shot, common, 128, 96, 2e-3, dir);
}

TEST_F(ViewerTest, RasterFramesWithPanelMatchRender) {
    const auto dir = output_dir();
    const std::filesystem::path shot = dir / "view.png";
    const std::string common = "--scene cornell --mode raster";
    std::string out;
    ASSERT_EQ(run_view(common + " --width 96 --height 96 --test-resize 128x80@2 --frames 4 --screenshot '" +
                           shot.string() + "'",
                       &out),
              0)
        << out;
    expect_matches_render(shot, common, 128, 80, 1e-3, dir);
}

// --scene random:SEED works in the viewer as in render: the same seed, the same image.
TEST_F(ViewerTest, RandomSceneScreenshotMatchesRender) {
    const auto dir = output_dir();
    const std::filesystem::path shot = dir / "view.png";
    const std::string common = "--scene random:5 --mode pt --spp 4 --denoise off";
    std::string out;
    ASSERT_EQ(
        run_view(common + " --width 96 --height 72 --frames 0 --no-ui --screenshot '" + shot.string() + "'", &out), 0)
        << out;
    EXPECT_EQ(out.find("validation"), std::string::npos) << out;
    expect_matches_render(shot, common, 96, 72, 1e-3, dir);
    EXPECT_EQ(run_view("--scene random:nope --frames 1", &out), 2) << out;
    EXPECT_NE(out.find("random:SEED"), std::string::npos) << out;
}

TEST_F(ViewerTest, OtherToneMapperMatchesRender) {
    // The display flags reach the viewer's pass as they reach render's (AgX punchy here).
    const auto dir = output_dir();
    const std::filesystem::path shot = dir / "view_agx.png";
    const std::string common = "--scene cornell --mode raster --tonemap agx --agx-look punchy";
    std::string out;
    ASSERT_EQ(run_view(common + " --width 96 --height 80 --frames 3 --screenshot '" + shot.string() + "'", &out), 0)
        << out;
    EXPECT_EQ(out.find("validation"), std::string::npos) << out;
    expect_matches_render(shot, common, 96, 80, 1e-3, dir);
}

TEST_F(ViewerTest, HdrRequestFallsBackToSdrOnLavapipe) {
    // lavapipe's surfaces offer no HDR color space: --hdr auto presents SDR, validation clean, and
    // the screenshot matches render.
    const auto dir = output_dir();
    const std::filesystem::path shot = dir / "view_hdr.png";
    const std::string common = "--scene cornell --mode raster";
    std::string out;
    ASSERT_EQ(
        run_view(common + " --hdr auto --width 64 --height 48 --frames 2 --screenshot '" + shot.string() + "'", &out),
        0)
        << out;
    EXPECT_EQ(out.find("validation"), std::string::npos) << out;
    expect_matches_render(shot, common, 64, 48, 1e-3, dir);
}

TEST_F(ViewerTest, BadArgumentsFailBeforeOpeningAWindow) {
    std::string out;
    EXPECT_EQ(run_view("--tonemap bogus --frames 1", &out), 2) << out;
    EXPECT_NE(out.find("aces, aces-hill, agx, pbr-neutral, reinhard, none"), std::string::npos) << out;
    EXPECT_EQ(run_view("--hdr bright --frames 1", &out), 2) << out;
    EXPECT_NE(out.find("--hdr"), std::string::npos) << out;
    EXPECT_EQ(run_view("--present-mode sometimes --frames 1", &out), 2) << out;
    EXPECT_NE(out.find("--present-mode"), std::string::npos) << out;
    EXPECT_EQ(run_view("--screenshot shot.jpg --frames 1", &out), 2) << out;
    EXPECT_EQ(run_view("--test-resize big --frames 1", &out), 2) << out;
}

TEST(ViewerNoDisplay, SuggestsRender) {
    if (himalaya_binary().empty()) GTEST_SKIP() << "the himalaya binary is not built";
    std::string out;
    const int rc = run_command("env -u DISPLAY -u WAYLAND_DISPLAY " + binary() + " view --frames 1", &out);
    EXPECT_NE(rc, 0) << out;
    EXPECT_NE(out.find("himalaya render"), std::string::npos) << out;
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << "one line: " << out;
}

}  // namespace
}  // namespace himalaya::test
