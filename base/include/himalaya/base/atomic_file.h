#pragma once
// Atomic file replacement: write a temporary file next to the destination, then rename it over
// the destination, so a failed or interrupted write never leaves a half-written output behind.
#include <himalaya/base/result.h>

#include <filesystem>
#include <functional>

namespace himalaya::base {

// Calls `writer` with a fresh temporary path in dest's folder (".<name>.tmp-<pid>-<counter>"),
// then renames that file over `dest`. If `writer` fails (or throws) or the rename fails, the
// temporary file is removed, `dest` is left exactly as it was and the error is returned.
// Fails with kNotFound when dest's folder does not exist, kInvalidArgument when `dest` names a
// folder. Thread-safe: concurrent calls use distinct temporary names. The writer's messages should
// name `dest`, not the temporary path (the user never sees the latter).
Status write_file_atomically(const std::filesystem::path& dest,
                             const std::function<Status(const std::filesystem::path& temp)>& writer);

}  // namespace himalaya::base
