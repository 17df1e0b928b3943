#include <himalaya/base/atomic_file.h>

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

#include "support/test_paths.h"

namespace fs = std::filesystem;
using himalaya::ErrorCode;
using himalaya::make_error;
using himalaya::Status;
using himalaya::base::write_file_atomically;

namespace {

void put(const fs::path& path, const std::string& text) {
    std::ofstream(path, std::ios::binary) << text;
}

std::string get(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::vector<std::string> entries(const fs::path& dir) {
    std::vector<std::string> names;
    for (const auto& entry : fs::directory_iterator(dir)) names.push_back(entry.path().filename().string());
    return names;
}

}  // namespace

TEST(AtomicFile, WritesThroughATempFileInTheSameFolder) {
    const fs::path dir = himalaya::test::output_dir();
    const fs::path dest = dir / "out.txt";
    fs::path seen;
    const Status status = write_file_atomically(dest, [&](const fs::path& temp) -> Status {
        seen = temp;
        EXPECT_FALSE(fs::exists(dest));
        put(temp, "hello");
        return {};
    });
    ASSERT_TRUE(status) << status.error().message;
    EXPECT_EQ(seen.parent_path(), dir);
    EXPECT_EQ(seen.filename().string().rfind(".out.txt.tmp-", 0), 0u) << seen;
    EXPECT_EQ(get(dest), "hello");
    EXPECT_EQ(entries(dir), std::vector<std::string>{"out.txt"});
}

TEST(AtomicFile, ReplacesAnExistingDestination) {
    const fs::path dest = himalaya::test::output_dir() / "out.txt";
    put(dest, "old");
    ASSERT_TRUE(write_file_atomically(dest, [](const fs::path& temp) -> Status {
        put(temp, "new");
        return {};
    }));
    EXPECT_EQ(get(dest), "new");
}

TEST(AtomicFile, EachCallGetsADistinctTempName) {
    const fs::path dest = himalaya::test::output_dir() / "out.txt";
    std::vector<fs::path> temps;
    for (int i = 0; i < 2; ++i) {
        ASSERT_TRUE(write_file_atomically(dest, [&](const fs::path& temp) -> Status {
            temps.push_back(temp);
            put(temp, "x");
            return {};
        }));
    }
    EXPECT_NE(temps[0], temps[1]);
}

TEST(AtomicFile, FailingWriterLeavesNoFileBehind) {
    const fs::path dir = himalaya::test::output_dir();
    const fs::path dest = dir / "out.txt";
    const Status status = write_file_atomically(dest, [](const fs::path& temp) -> Status {
        put(temp, "half-writ");
        return make_error(ErrorCode::kIoError, "disk on fire");
    });
    ASSERT_FALSE(status);
    EXPECT_EQ(status.error().code, ErrorCode::kIoError);
    EXPECT_EQ(status.error().message, "disk on fire");
    EXPECT_TRUE(entries(dir).empty());
}

TEST(AtomicFile, FailingWriterLeavesAnExistingDestinationUntouched) {
    const fs::path dir = himalaya::test::output_dir();
    const fs::path dest = dir / "out.txt";
    put(dest, "precious");
    const Status status = write_file_atomically(dest, [](const fs::path& temp) -> Status {
        put(temp, "garbage");
        return make_error(ErrorCode::kIoError, "failed");
    });
    ASSERT_FALSE(status);
    EXPECT_EQ(get(dest), "precious");
    EXPECT_EQ(entries(dir), std::vector<std::string>{"out.txt"});
}

TEST(AtomicFile, ThrowingWriterBecomesAnError) {
    const fs::path dir = himalaya::test::output_dir();
    const fs::path dest = dir / "out.txt";
    put(dest, "precious");
    const Status status = write_file_atomically(dest, [](const fs::path& temp) -> Status {
        put(temp, "garbage");
        throw std::runtime_error("boom");
    });
    ASSERT_FALSE(status);
    EXPECT_NE(status.error().message.find("boom"), std::string::npos);
    EXPECT_NE(status.error().message.find("out.txt"), std::string::npos);
    EXPECT_EQ(get(dest), "precious");
    EXPECT_EQ(entries(dir), std::vector<std::string>{"out.txt"});
}

TEST(AtomicFile, WriterThatCreatesNoFileFails) {
    const fs::path dir = himalaya::test::output_dir();
    const Status status = write_file_atomically(dir / "out.txt", [](const fs::path&) -> Status { return {}; });
    ASSERT_FALSE(status);
    EXPECT_EQ(status.error().code, ErrorCode::kInternal);
    EXPECT_TRUE(entries(dir).empty());
}

TEST(AtomicFile, MissingFolderIsNotFound) {
    const fs::path dest = himalaya::test::output_dir() / "no-such-folder" / "out.txt";
    bool called = false;
    const Status status = write_file_atomically(dest, [&](const fs::path&) -> Status {
        called = true;
        return {};
    });
    ASSERT_FALSE(status);
    EXPECT_FALSE(called);
    EXPECT_EQ(status.error().code, ErrorCode::kNotFound);
    EXPECT_NE(status.error().message.find("no-such-folder"), std::string::npos) << status.error().message;
}

TEST(AtomicFile, FolderAsDestinationIsRejected) {
    const fs::path dir = himalaya::test::output_dir();
    const Status status = write_file_atomically(dir, [](const fs::path&) -> Status { return {}; });
    ASSERT_FALSE(status);
    EXPECT_EQ(status.error().code, ErrorCode::kInvalidArgument);
}
