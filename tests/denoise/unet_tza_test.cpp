// TZA reader and writer: round trip, the exact byte layout, and every corruption case.
#include <himalaya/base/host_image.h>
#include <himalaya/denoise/unet/tza.h>

#include "support/test_paths.h"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>

namespace himalaya::denoise {
using namespace himalaya::base;  // NOLINT(google-build-using-namespace): test code
namespace {

std::vector<uint8_t> sample_bytes() {
    static const std::vector<float> weights = {1.0f, -2.5f, 0.125f, 65504.0f, 3.0f, 0.0f};
    static const std::vector<float> bias = {0.5f, -0.75f};
    const TzaWriteTensor tensors[] = {
        {"enc_conv0.weight", {2, 3, 1, 1}, "oihw", TzaDtype::kFloat16, weights},
        {"enc_conv0.bias", {2}, "x", TzaDtype::kFloat32, bias},
    };
    auto bytes = encode_tza(tensors);
    EXPECT_TRUE(bytes) << bytes.error().message;
    return *bytes;
}

void put_u64(std::vector<uint8_t>& b, size_t at, uint64_t v) {
    for (unsigned i = 0; i < 8; ++i) b[at + i] = uint8_t(v >> (8 * i));
}

uint64_t get_u64(const std::vector<uint8_t>& b, size_t at) {
    uint64_t v = 0;
    for (unsigned i = 0; i < 8; ++i) v |= uint64_t(b[at + i]) << (8 * i);
    return v;
}

// Offset of the first table entry (after the u32 count).
size_t first_entry(const std::vector<uint8_t>& b) {
    return size_t(get_u64(b, 4)) + 4;
}

void expect_format_error(std::vector<uint8_t> bytes, const std::string& needle) {
    auto archive = TzaArchive::parse(std::move(bytes), "w.tza");
    ASSERT_FALSE(archive);
    EXPECT_EQ(archive.error().code, ErrorCode::kFormatError);
    EXPECT_NE(archive.error().message.find("w.tza"), std::string::npos) << archive.error().message;
    EXPECT_NE(archive.error().message.find(needle), std::string::npos) << archive.error().message;
}

TEST(Tza, LayoutMatchesTheOidnWriter) {
    const std::vector<uint8_t> b = sample_bytes();
    EXPECT_EQ(b[0], 0xD7);
    EXPECT_EQ(b[1], 0x41);
    EXPECT_EQ(b[2], 2);
    EXPECT_EQ(b[3], 0);
    // Blobs at 64 and 128 (6 halves, then padding); table at 192; file ends after the last entry.
    EXPECT_EQ(get_u64(b, 4), 192u);
    const size_t entry0 = 2 + 16 + 1 + 4 * 4 + 4 + 1 + 8;
    const size_t entry1 = 2 + 14 + 1 + 4 + 1 + 1 + 8;
    EXPECT_EQ(b.size(), 192 + 4 + entry0 + entry1);
    for (size_t i = 12; i < 64; ++i) EXPECT_EQ(b[i], 0) << i;
}

TEST(Tza, RoundTripsThroughAFile) {
    const auto dir = test::output_dir();
    std::vector<float> weights(size_t{2} * 3 * 3 * 3);
    for (size_t i = 0; i < weights.size(); ++i) weights[i] = float(i) * 0.25f - 3.0f;
    const std::vector<float> bias = {1.0f / 3.0f, -7.0f};
    const TzaWriteTensor tensors[] = {
        {"dec_conv0.weight", {2, 3, 3, 3}, "oihw", TzaDtype::kFloat16, weights},
        {"dec_conv0.bias", {2}, "x", TzaDtype::kFloat32, bias},
    };
    ASSERT_TRUE(write_tza(dir / "w.tza", tensors));
    auto archive = TzaArchive::load(dir / "w.tza");
    ASSERT_TRUE(archive) << archive.error().message;
    ASSERT_EQ(archive->tensors().size(), 2u);
    const TzaTensor* w = archive->find("dec_conv0.weight");
    const TzaTensor* b = archive->find("dec_conv0.bias");
    ASSERT_TRUE(w && b);
    EXPECT_EQ(archive->find("nope"), nullptr);
    EXPECT_EQ(w->dims, (std::vector<uint32_t>{2, 3, 3, 3}));
    EXPECT_EQ(w->layout, "oihw");
    EXPECT_EQ(w->dtype, TzaDtype::kFloat16);
    EXPECT_EQ(w->offset % 64, 0u);
    EXPECT_EQ(b->dtype, TzaDtype::kFloat32);
    EXPECT_EQ(archive->read_floats(*w), weights);  // all exactly representable in fp16
    EXPECT_EQ(archive->read_floats(*b), bias);     // fp32 is exact
}

TEST(Tza, Fp16RoundsToNearest) {
    const std::vector<float> v = {1.0f / 3.0f};
    const TzaWriteTensor t[] = {{"a", {1}, "x", TzaDtype::kFloat16, v}};
    auto archive = TzaArchive::parse(*encode_tza(t), "mem");
    ASSERT_TRUE(archive);
    EXPECT_FLOAT_EQ(archive->read_floats(archive->tensors()[0])[0], 0.333251953125f);
}

TEST(Tza, MissingFileIsNotFound) {
    auto archive = TzaArchive::load(test::output_dir() / "absent.tza");
    ASSERT_FALSE(archive);
    EXPECT_EQ(archive.error().code, ErrorCode::kNotFound);
    EXPECT_NE(archive.error().message.find("absent.tza"), std::string::npos);
}

TEST(Tza, RejectsWrongMagic) {
    auto b = sample_bytes();
    b[0] = 'P';
    expect_format_error(b, "magic");
}

TEST(Tza, RejectsWrongMajorVersion) {
    auto b = sample_bytes();
    b[2] = 1;
    expect_format_error(b, "version 1");
}

TEST(Tza, IgnoresMinorVersion) {
    auto b = sample_bytes();
    b[3] = 7;
    EXPECT_TRUE(TzaArchive::parse(b, "w.tza"));
}

TEST(Tza, RejectsTruncatedHeader) {
    auto b = sample_bytes();
    b.resize(7);
    expect_format_error(b, "truncated header");
    expect_format_error({}, "truncated header");
}

TEST(Tza, RejectsTableOffsetOutOfBounds) {
    auto b = sample_bytes();
    put_u64(b, 4, b.size() + 1);
    expect_format_error(b, "table offset out of bounds");
    put_u64(b, 4, ~uint64_t(0));
    expect_format_error(b, "table offset out of bounds");
}

TEST(Tza, RejectsTruncatedTable) {
    const auto full = sample_bytes();
    // Cut the file at every byte of the table: each cut must be reported, none may crash.
    for (size_t cut = size_t(get_u64(full, 4)); cut < full.size(); ++cut) {
        auto b = full;
        b.resize(cut);
        auto archive = TzaArchive::parse(std::move(b), "w.tza");
        ASSERT_FALSE(archive) << cut;
        EXPECT_NE(archive.error().message.find("truncated"), std::string::npos) << archive.error().message;
    }
}

TEST(Tza, RejectsTruncatedData) {
    // Table first, data after it, then the data is cut: the data range leaves the file.
    auto b = sample_bytes();
    const size_t entry = first_entry(b);
    const size_t offset_field = entry + 2 + 16 + 1 + 16 + 4 + 1;
    put_u64(b, offset_field, b.size() - 4);  // 12 bytes of fp16 do not fit in the last 4
    expect_format_error(b, "extends past the end");
}

TEST(Tza, RejectsDataOffsetOutOfBounds) {
    auto b = sample_bytes();
    const size_t offset_field = first_entry(b) + 2 + 16 + 1 + 16 + 4 + 1;
    put_u64(b, offset_field, ~uint64_t(0) - 3);
    expect_format_error(b, "extends past the end");
}

TEST(Tza, RejectsHugeDimensions) {
    auto b = sample_bytes();
    const size_t dims = first_entry(b) + 2 + 16 + 1;
    for (size_t i = 0; i < 16; ++i) b[dims + i] = 0xff;  // 4 x (2^32 - 1): overflows 64 bits
    expect_format_error(b, "extends past the end");
}

TEST(Tza, RejectsUnknownDtype) {
    auto b = sample_bytes();
    const size_t dtype = first_entry(b) + 2 + 16 + 1 + 16 + 4;
    ASSERT_EQ(b[dtype], 'h');
    b[dtype] = 'q';
    expect_format_error(b, "unsupported data type 'q'");
}

TEST(Tza, RejectsBadRank) {
    auto b = sample_bytes();
    const size_t rank = first_entry(b) + 2 + 16;
    ASSERT_EQ(b[rank], 4);
    b[rank] = 0;
    expect_format_error(b, "invalid rank 0");
    b[rank] = 200;
    expect_format_error(b, "invalid rank 200");
}

TEST(Tza, RejectsNameRunningPastTheEnd) {
    auto b = sample_bytes();
    const size_t entry = first_entry(b);
    b[entry] = 0xff;
    b[entry + 1] = 0xff;
    expect_format_error(b, "truncated");
}

TEST(Tza, RejectsDuplicateNames) {
    const std::vector<float> v = {1.0f};
    const TzaWriteTensor t[] = {{"a", {1}, "x", TzaDtype::kFloat32, v}, {"b", {1}, "x", TzaDtype::kFloat32, v}};
    auto b = *encode_tza(t);
    const size_t second = first_entry(b) + 2 + 1 + 1 + 4 + 1 + 1 + 8;
    ASSERT_EQ(b[second + 2], 'b');
    b[second + 2] = 'a';
    expect_format_error(b, "duplicate");
}

TEST(Tza, RandomCorruptionNeverCrashes) {
    const auto full = sample_bytes();
    uint32_t state = 12345;
    for (int round = 0; round < 2000; ++round) {
        auto b = full;
        for (int k = 0; k < 3; ++k) {
            state = state * 1664525u + 1013904223u;
            b[state % b.size()] = uint8_t(state >> 24);
        }
        auto archive = TzaArchive::parse(std::move(b), "w.tza");
        if (archive) {
            for (const TzaTensor& t : archive->tensors()) (void)archive->read_floats(t);
        }
    }
}

TEST(Tza, WriterRejectsInconsistentTensors) {
    const std::vector<float> v = {1.0f, 2.0f};
    const TzaWriteTensor wrong_count[] = {{"a", {3}, "x", TzaDtype::kFloat32, v}};
    EXPECT_EQ(encode_tza(wrong_count).error().code, ErrorCode::kInvalidArgument);
    const TzaWriteTensor wrong_layout[] = {{"a", {2}, "oihw", TzaDtype::kFloat32, v}};
    EXPECT_EQ(encode_tza(wrong_layout).error().code, ErrorCode::kInvalidArgument);
    const TzaWriteTensor duplicate[] = {{"a", {2}, "x", TzaDtype::kFloat32, v}, {"a", {2}, "x", TzaDtype::kFloat32, v}};
    EXPECT_EQ(encode_tza(duplicate).error().code, ErrorCode::kInvalidArgument);
}

TEST(Tza, FailedWriteLeavesNothing) {
    const auto dir = test::output_dir();
    const std::vector<float> v = {1.0f};
    const TzaWriteTensor t[] = {{"a", {1}, "x", TzaDtype::kFloat32, v}};
    EXPECT_FALSE(write_tza(dir / "missing_folder" / "w.tza", t));
    EXPECT_FALSE(std::filesystem::exists(dir / "missing_folder"));
}

}  // namespace
}  // namespace himalaya::denoise
