// The input policy (input_policy.h): regular files only, size limits against the file's real size,
// paths inside the scene's folder, names made printable, limits read from the environment.
#include <himalaya/base/input_policy.h>

#include <gtest/gtest.h>

#include <sys/stat.h>

#include <cstdlib>
#include <fstream>

#include "support/test_paths.h"

namespace fs = std::filesystem;
using himalaya::ErrorCode;
using himalaya::base::InputPolicy;

TEST(InputPolicy, OnlyRegularFilesWithinTheSizeLimit) {
    const fs::path dir = himalaya::test::output_dir();
    std::ofstream(dir / "ten.bin", std::ios::binary) << "0123456789";
    auto ok = himalaya::base::check_input_file(dir / "ten.bin", 10);
    ASSERT_TRUE(ok) << ok.error().message;
    EXPECT_EQ(*ok, 10u);
    auto big = himalaya::base::check_input_file(dir / "ten.bin", 9, "weights file", "HIMALAYA_MAX_WEIGHT_BYTES");
    ASSERT_FALSE(big);
    EXPECT_EQ(big.error().code, ErrorCode::kFormatError);
    EXPECT_NE(big.error().message.find("weights file '"), std::string::npos) << big.error().message;
    EXPECT_NE(big.error().message.find("HIMALAYA_MAX_WEIGHT_BYTES"), std::string::npos) << big.error().message;
    ASSERT_EQ(::mkfifo((dir / "fifo").c_str(), 0600), 0);
    for (const fs::path& odd : {dir / "fifo", fs::path("/dev/zero"), dir}) {
        auto refused = himalaya::base::check_input_file(odd, 1u << 30);
        ASSERT_FALSE(refused) << odd;
        EXPECT_EQ(refused.error().code, ErrorCode::kIoError) << odd;
    }
    auto missing = himalaya::base::check_input_file(dir / "missing", 10);
    ASSERT_FALSE(missing);
    EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
}

TEST(InputPolicy, ImageSizeAgainstSidePixelsAndFileSize) {
    InputPolicy p;
    EXPECT_TRUE(himalaya::base::check_image_size(1024, 1024, 1, p));  // small images skip the ratio test
    EXPECT_FALSE(himalaya::base::check_image_size(1024, 1025, 1, p));
    EXPECT_FALSE(himalaya::base::check_image_size(0, 480, 1000, p));
    EXPECT_FALSE(himalaya::base::check_image_size(65537, 1, 1u << 30, p));
    EXPECT_FALSE(himalaya::base::check_image_size(65536, 65536, uint64_t(1) << 40, p));  // 2^32 pixels
    // 16384 x 16384 = 2^28 pixels: fine from a 256 KiB file (1024 pixels per byte), not from 8 KiB.
    EXPECT_TRUE(himalaya::base::check_image_size(16384, 16384, uint64_t(300) * 1024, p));
    const himalaya::Status tiny = himalaya::base::check_image_size(16384, 16384, uint64_t(8) * 1024, p);
    ASSERT_FALSE(tiny);
    EXPECT_NE(tiny.error().message.find("HIMALAYA_MAX_PIXELS_PER_BYTE"), std::string::npos);
    p.max_pixels_per_byte = 1u << 20;  // raised: allowed
    EXPECT_TRUE(himalaya::base::check_image_size(16384, 16384, uint64_t(8) * 1024, p));
}

TEST(InputPolicy, PathsStayInsideTheFolderUnlessAllowed) {
    const fs::path dir = himalaya::test::output_dir();
    fs::create_directories(dir / "scene" / "textures");
    fs::create_directories(dir / "elsewhere");
    InputPolicy p;
    EXPECT_TRUE(himalaya::base::check_inside_folder(dir / "scene" / "textures" / "a.png", dir / "scene", "x", p));
    EXPECT_TRUE(himalaya::base::check_inside_folder(dir / "scene" / "./b.bin", dir / "scene", "x", p));
    EXPECT_FALSE(himalaya::base::check_inside_folder(dir / "scene" / "../elsewhere/a.png", dir / "scene", "x", p));
    EXPECT_FALSE(himalaya::base::check_inside_folder("/etc/passwd", dir / "scene", "/etc/passwd", p));
    EXPECT_FALSE(himalaya::base::check_inside_folder(dir / "scene", dir / "scene", ".", p));  // the folder itself
    // A symbolic link inside pointing outside is outside.
    fs::create_directory_symlink(dir / "elsewhere", dir / "scene" / "link");
    EXPECT_FALSE(himalaya::base::check_inside_folder(dir / "scene" / "link" / "a.png", dir / "scene", "x", p));
    p.allow_paths_outside_scene = true;
    EXPECT_TRUE(himalaya::base::check_inside_folder("/etc/passwd", dir / "scene", "/etc/passwd", p));
}

TEST(InputPolicy, PrintableReplacesControlCharactersAndKeepsUtf8) {
    EXPECT_EQ(himalaya::base::printable("plain name.R"), "plain name.R");
    EXPECT_EQ(himalaya::base::printable("a\x1b[2Jb"), "a?[2Jb");
    EXPECT_EQ(himalaya::base::printable("t\tn\nd\x7f"), "t?n?d?");
    EXPECT_EQ(himalaya::base::printable("caf\xc3\xa9"), "caf\xc3\xa9");  // é kept
    EXPECT_EQ(himalaya::base::printable("x\xc2\x9b"
                                        "31m"),
              "x?31m");  // U+009B (CSI) replaced
    EXPECT_EQ(himalaya::base::printable("x\x9b"
                                        "31m"),
              "x?31m");  // a raw C1 byte too
}

TEST(InputPolicy, LimitsFromTheEnvironment) {
    InputPolicy p;
    ::setenv("HIMALAYA_MAX_ACCESSOR_COUNT", "1234", 1);
    ASSERT_TRUE(himalaya::base::apply_policy_environment(p));
    EXPECT_EQ(p.max_accessor_count, 1234u);
    for (const char* bad : {"-5", "0", "12abc", "lots"}) {
        ::setenv("HIMALAYA_MAX_ACCESSOR_COUNT", bad, 1);
        const himalaya::Status st = himalaya::base::apply_policy_environment(p);
        ASSERT_FALSE(st) << bad;
        EXPECT_NE(st.error().message.find("HIMALAYA_MAX_ACCESSOR_COUNT"), std::string::npos);
    }
    ::unsetenv("HIMALAYA_MAX_ACCESSOR_COUNT");
}
