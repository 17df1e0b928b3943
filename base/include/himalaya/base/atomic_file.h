#pragma once
// Atomic file replacement: write a temporary file next to the destination, then rename it over
// the destination, so a failed or interrupted write never leaves a half-written output behind.
// A FileBatch extends this to several files that appear together or not at all.
#include <himalaya/base/result.h>

#include <filesystem>
#include <functional>
#include <vector>

namespace himalaya::base {

// Writes a file through a temporary path: `writer` writes the temporary file it is given.
using FileWriter = std::function<Status(const std::filesystem::path& temp)>;

// Calls `writer` with a fresh temporary path in dest's folder (".<name>.tmp-<pid>-<counter>"),
// then renames that file over `dest`. If `writer` fails (or throws) or the rename fails, the
// temporary file is removed, `dest` is left exactly as it was and the error is returned.
// Fails with kNotFound when dest's folder does not exist, kInvalidArgument when `dest` names a
// folder. Thread-safe: concurrent calls use distinct temporary names. The writer's messages should
// name `dest`, not the temporary path (the user never sees the latter).
Status write_file_atomically(const std::filesystem::path& dest, const FileWriter& writer);

// Outputs of one command (a render and its AOVs) committed together: write() stages each file in a
// temporary file as write_file_atomically does, commit() renames them all once every write has
// succeeded. Destroying a batch that was not committed (a failed write, a failed check after the
// writes) removes its temporary files, and no destination is touched. A rename failing inside
// commit() (rare: same folder, already written) leaves the files renamed before it in place and
// removes the rest. Not thread-safe: one thread per batch.
class FileBatch {
public:
    FileBatch() = default;
    FileBatch(const FileBatch&) = delete;
    FileBatch& operator=(const FileBatch&) = delete;
    ~FileBatch();

    // Stages `dest`; on failure nothing of it remains and commit() will refuse.
    [[nodiscard]] Status write(const std::filesystem::path& dest, const FileWriter& writer);
    // Renames every staged file over its destination, in the order written. kInvalidOperation
    // after a failed write() (the batch is incomplete).
    [[nodiscard]] Status commit();

private:
    struct Staged {
        std::filesystem::path temp;
        std::filesystem::path dest;
        int slot = -1;  // in the signal-cleanup registry, or -1
    };
    std::vector<Staged> staged_;
    bool failed_ = false;
};

// Installs SIGINT and SIGTERM handlers (once; later calls do nothing) that remove every temporary
// file a write_file_atomically or FileBatch of this process has open or staged, then let the signal
// end the process as it would have (the previous handler or the default action). For programs; a
// library host keeps its own handlers and need not call it.
void remove_temporary_files_on_signals();

}  // namespace himalaya::base
