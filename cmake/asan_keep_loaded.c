/* Linked into the test executables and the `himalaya` binary of the ASan build only.
 *
 * The Vulkan loader dlcloses the driver (lavapipe, with LLVM) and the validation layer when the
 * instance is destroyed. What they keep until exit is then reported by LeakSanitizer from a module
 * that is no longer mapped: the frames cannot be named, so tests/lsan.supp cannot match them and
 * real leaks drown among them. Opening the libraries once more with RTLD_NODELETE keeps them mapped
 * for the whole process (RTLD_LOCAL: nothing is interposed; a missing library is simply skipped). */
#define _GNU_SOURCE
#include <dlfcn.h>

__attribute__((constructor)) static void himalaya_asan_keep_vulkan_modules_loaded(void) {
    static const char* const kModules[] = {"libvulkan_lvp.so", "libVkLayer_khronos_validation.so", "libvulkan.so.1"};
    for (unsigned i = 0; i < sizeof kModules / sizeof kModules[0]; ++i) {
        (void)dlopen(kModules[i], RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    }
}
