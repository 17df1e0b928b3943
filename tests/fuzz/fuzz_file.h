#pragma once
// Shared by the libFuzzer targets: the readers take paths, so each input is written to a file of
// this process (one per extension, in $TMPDIR or /tmp) before it is read. Nothing is kept.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace himalaya::fuzz {

// Writes `data` to the process's file with extension `ext` (".exr") and returns its path.
inline std::filesystem::path input_file(const uint8_t* data, size_t size, const char* ext) {
    const char* tmp = std::getenv("TMPDIR");
    const std::filesystem::path path =
        std::filesystem::path(tmp && *tmp ? tmp : "/tmp") / ("himalaya_fuzz_" + std::to_string(::getpid()) + ext);
    std::FILE* file = std::fopen(path.c_str(), "wb");
    if (file == nullptr) std::abort();
    if (size != 0 && std::fwrite(data, 1, size, file) != size) std::abort();
    std::fclose(file);
    return path;
}

}  // namespace himalaya::fuzz
