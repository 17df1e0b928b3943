#include "support/test_env.h"

#include <cstdlib>
#include <mutex>

namespace himalaya::test {

void ensure_test_environment() {
    static std::once_flag once;
    std::call_once(once, [] {
        setenv("VK_DRIVER_FILES", HIMALAYA_LVP_ICD, 0);
        setenv("VK_ICD_FILENAMES", HIMALAYA_LVP_ICD, 0);
        setenv("HIMALAYA_VALIDATION", "1", 0);
        setenv("LP_NUM_THREADS", "2", 0);
#if defined(__SANITIZE_ADDRESS__)
        setenv("LSAN_OPTIONS", "print_suppressions=0:suppressions=" HIMALAYA_LSAN_SUPPRESSIONS, 0);
        setenv("UBSAN_OPTIONS", "print_stacktrace=1:halt_on_error=1", 0);
#endif
#if defined(__SANITIZE_THREAD__)
        // The validation layer's worker threads are uninstrumented and swamp TSan with reports
        // about the layer's own internals; the regular run keeps validation on for every GPU test.
        setenv("HIMALAYA_TEST_VALIDATION", "0", 0);
        setenv("HIMALAYA_VALIDATION", "0", 1);
        // The `himalaya` children of the app tests (built with TSan too) read their options here.
        setenv("TSAN_OPTIONS", "halt_on_error=1 second_deadlock_stack=1 suppressions=" HIMALAYA_TSAN_SUPPRESSIONS, 0);
#endif
    });
}

}  // namespace himalaya::test

#if defined(__SANITIZE_ADDRESS__)
// Read by the ASan / LSan runtimes at start-up (the `himalaya` children get the same through
// the environment, see ensure_test_environment).
extern "C" const char* __asan_default_options() {
    return "detect_leaks=1:abort_on_error=0:strict_string_checks=1";
}
extern "C" const char* __lsan_default_options() {
    return "print_suppressions=0:suppressions=" HIMALAYA_LSAN_SUPPRESSIONS;
}
#endif

#if defined(__SANITIZE_THREAD__)
// Read by the TSan runtime at start-up.
extern "C" const char* __tsan_default_options() {
    return "halt_on_error=1 second_deadlock_stack=1 suppressions=" HIMALAYA_TSAN_SUPPRESSIONS;
}
#endif
