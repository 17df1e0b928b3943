#include "support/test_paths.h"

#include "support/test_env.h"

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <array>
#include <cstdio>

namespace himalaya::test {

std::filesystem::path output_dir(const std::string& suffix) {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "unnamed";
    for (char& c : name) {
        if (c == '/') c = '_';
    }
    if (!suffix.empty()) name += "." + suffix;
    std::filesystem::path dir = std::filesystem::path(HIMALAYA_TEST_OUTPUT_DIR) / name;
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
    std::filesystem::create_directories(dir);
    return dir;
}

std::filesystem::path himalaya_binary() {
#ifdef HIMALAYA_BINARY
    return HIMALAYA_BINARY;
#else
    return {};
#endif
}

int run_command(const std::string& command, std::string* output) {
    ensure_test_environment();
    const std::string full = command + " 2>&1";
    FILE* pipe = popen(full.c_str(), "r");
    if (!pipe) return -1;
    std::array<char, 4096> buffer{};
    std::string text;
    size_t n;
    while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) text.append(buffer.data(), n);
    const int status = pclose(pipe);
    if (output) *output = text;
    if (status == -1) return -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace himalaya::test
