// libFuzzer target for the TZA weights reader and the UNet built from it: parse() and
// UnetNetwork::from_archive must return a value or an Error for any bytes.
#include <himalaya/denoise/unet/tza.h>
#include <himalaya/denoise/unet/unet_network.h>

#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    auto archive = himalaya::denoise::TzaArchive::parse(std::vector<uint8_t>(data, data + size), "fuzz.tza");
    if (!archive) return 0;
    for (const auto& tensor : archive->tensors()) (void)archive->read_floats(tensor);
    (void)himalaya::denoise::UnetNetwork::from_archive(*archive);
    return 0;
}
