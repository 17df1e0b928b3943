// libFuzzer target for the glTF 2.0 loader (.gltf JSON and .glb, chosen by the contents):
// load_gltf must return a scene or an Error for any bytes (buffers and images as data URIs or GLB
// chunks; file URIs resolve inside the temporary folder only, as the policy requires).
#include <himalaya/scene/gltf_loader.h>

#include "fuzz_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::filesystem::path path = himalaya::fuzz::input_file(data, size, ".gltf");
    (void)himalaya::scene::load_gltf(path);
    return 0;
}
