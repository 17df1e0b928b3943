#include <himalaya/base/atomic_file.h>

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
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

// ---- FileBatch: a command's outputs all or none ------------------------------------------------

TEST(FileBatch, NothingAppearsBeforeCommitThenEverything) {
    const fs::path dir = himalaya::test::output_dir();
    himalaya::base::FileBatch batch;
    for (const char* name : {"a.txt", "b.txt"}) {
        ASSERT_TRUE(batch.write(dir / name, [&](const fs::path& temp) -> Status {
            put(temp, name);
            return {};
        }));
    }
    EXPECT_FALSE(fs::exists(dir / "a.txt"));
    EXPECT_FALSE(fs::exists(dir / "b.txt"));
    EXPECT_EQ(entries(dir).size(), 2u);  // the two staged temporaries
    ASSERT_TRUE(batch.commit());
    EXPECT_EQ(get(dir / "a.txt"), "a.txt");
    EXPECT_EQ(get(dir / "b.txt"), "b.txt");
    EXPECT_EQ(entries(dir).size(), 2u);
}

TEST(FileBatch, AFailedWriteCommitsNothingAndLeavesNoTemporaries) {
    const fs::path dir = himalaya::test::output_dir();
    put(dir / "a.txt", "old");
    {
        himalaya::base::FileBatch batch;
        ASSERT_TRUE(batch.write(dir / "a.txt", [&](const fs::path& temp) -> Status {
            put(temp, "new");
            return {};
        }));
        const Status failed = batch.write(dir / "b.txt", [&](const fs::path& temp) -> Status {
            put(temp, "partial");
            return make_error(ErrorCode::kIoError, "disk full");
        });
        EXPECT_FALSE(failed);
        const Status committed = batch.commit();
        ASSERT_FALSE(committed);
        EXPECT_EQ(committed.error().code, ErrorCode::kInvalidOperation);
    }
    EXPECT_EQ(get(dir / "a.txt"), "old");  // untouched
    EXPECT_FALSE(fs::exists(dir / "b.txt"));
    EXPECT_EQ(entries(dir), std::vector<std::string>{"a.txt"});
}

TEST(FileBatch, AnUncommittedBatchRemovesItsTemporaries) {
    const fs::path dir = himalaya::test::output_dir();
    {
        himalaya::base::FileBatch batch;
        ASSERT_TRUE(batch.write(dir / "a.txt", [&](const fs::path& temp) -> Status {
            put(temp, "a");
            return {};
        }));
        // e.g. a --maxerror check failing after the writes: the batch is dropped.
    }
    EXPECT_TRUE(entries(dir).empty());
}

// SIGTERM and SIGINT while a write is in progress (here: from inside the writer, after the
// temporary file exists) remove the temporaries of every batch, then end the process by that
// signal. Runs in a child process: the signal is real.
TEST(FileBatch, SignalsRemoveTemporaryFilesAndStillEndTheProcess) {
    for (const int sig : {SIGTERM, SIGINT}) {
        const fs::path dir = himalaya::test::output_dir(std::to_string(sig));
        const pid_t child = fork();
        ASSERT_GE(child, 0);
        if (child == 0) {
            himalaya::base::remove_temporary_files_on_signals();
            himalaya::base::FileBatch staged;
            (void)staged.write(dir / "staged.txt", [&](const fs::path& temp) -> Status {
                put(temp, "staged");
                return {};
            });
            (void)himalaya::base::write_file_atomically(dir / "writing.txt", [&](const fs::path& temp) -> Status {
                put(temp, "half");
                ::raise(sig);
                return {};
            });
            ::_exit(0);  // not reached: the signal ends the process
        }
        int status = 0;
        ASSERT_EQ(::waitpid(child, &status, 0), child);
        ASSERT_TRUE(WIFSIGNALED(status)) << "exit status " << status;
        EXPECT_EQ(WTERMSIG(status), sig);
        EXPECT_TRUE(entries(dir).empty()) << entries(dir).size() << " file(s) left, e.g. " << entries(dir)[0];
    }
}
