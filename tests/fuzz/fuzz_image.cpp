// libFuzzer target for one image reader, chosen at build time by HIMALAYA_FUZZ_EXT (".exr",
// ".pfm", ".png", ".hdr"): read_image must return a value or an Error for any bytes, never crash,
// hang or allocate beyond the input policy. For .exr also the layer listing and the denoiser's
// multilayer reader, which walk the headers differently.
#include <himalaya/io/image_io.h>

#include "fuzz_file.h"

#include <cstring>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::filesystem::path path = himalaya::fuzz::input_file(data, size, HIMALAYA_FUZZ_EXT);
    auto image = himalaya::io::read_image(path);
    if (image && image->pixels.size() != image->pixel_count() * image->channels) __builtin_trap();
    if (std::strcmp(HIMALAYA_FUZZ_EXT, ".exr") == 0) {
        (void)himalaya::io::read_exr_info(path);
        (void)himalaya::io::read_denoise_inputs(path);
    }
    return 0;
}
