#pragma once
// The OIDN UNet family as data: the layer program (convs, pools, upsamples, concats) and its fp32
// weights, detected from a TZA archive. No compute here; UnetEngine runs it with oneDNN.
//
// Threading: immutable after creation; share it freely (std::shared_ptr<const UnetNetwork>).
#include <himalaya/denoise/unet/tza.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace himalaya::denoise {

// "UNet" (unet, unet_small) or "UNetLarge" (unet_large, unet_xl), picked by enc_conv1b.weight.
enum class UnetArchitecture { kUnet, kUnetLarge };

// One 3x3 conv ("same" padding, bias), followed by ReLU (the last one too, as the OIDN runtime does).
struct UnetConv {
    std::string name;  // tensor prefix, e.g. "enc_conv0"
    uint32_t in_channels = 0;
    uint32_t out_channels = 0;
    std::vector<float> weights;  // O x I x 3 x 3, row-major
    std::vector<float> bias;     // O
};

// One step of the program. Tensors are numbered: 0 is the encoded network input, each op adds one.
struct UnetOp {
    enum class Kind { kConv, kPool, kUpsample, kConcat };
    Kind kind = Kind::kConv;
    int src0 = 0;
    int src1 = -1;  // concat only: the skip tensor (order is [src0 = upsampled, src1 = skip])
    int conv = -1;  // conv only: index into convs()
};

// Shape of a program tensor: channels, and resolution as 1/scale of the padded input.
struct UnetTensorShape {
    uint32_t channels = 0;
    uint32_t scale = 1;
};

class UnetNetwork {
public:
    // Builds the network from weights: architecture by tensor names, channel counts from the
    // weight shapes (checked against each other, incl. the concat sums). kFormatError names the
    // missing or mismatched tensor.
    [[nodiscard]] static Result<UnetNetwork> from_archive(const TzaArchive& archive);
    [[nodiscard]] static Result<UnetNetwork> load(const std::filesystem::path& path);

    [[nodiscard]] UnetArchitecture architecture() const { return architecture_; }
    // "unet", "unet_small", "unet_large", "unet_xl", or "unet (custom)" / "unet_large (custom)".
    [[nodiscard]] const std::string& model_name() const { return model_name_; }
    [[nodiscard]] uint32_t input_channels() const { return shapes_[0].channels; }
    [[nodiscard]] const std::vector<UnetConv>& convs() const { return convs_; }
    [[nodiscard]] const std::vector<UnetOp>& ops() const { return ops_; }
    // shapes()[0] is the input, shapes()[i + 1] the result of ops()[i].
    [[nodiscard]] const std::vector<UnetTensorShape>& shapes() const { return shapes_; }
    // Receptive field in px (174 UNet, 202 UNetLarge) and OIDN's tile overlap (96 / 112).
    [[nodiscard]] uint32_t receptive_field() const;
    [[nodiscard]] uint32_t tile_overlap() const;
    // Multiply-accumulates per px of the padded input (convs only), e.g. 125,406 for unet, 9 inputs.
    [[nodiscard]] double macs_per_pixel() const;
    // FLOPs (2 per MAC) of one pass over a padded tensor of width x height (multiples of 16).
    [[nodiscard]] double flops(uint32_t padded_width, uint32_t padded_height) const;
    // Bytes of the fp32 weights and biases.
    [[nodiscard]] uint64_t weight_bytes() const;
    [[nodiscard]] const std::string& source() const { return source_; }

private:
    UnetArchitecture architecture_ = UnetArchitecture::kUnet;
    std::string model_name_;
    std::string source_;
    std::vector<UnetConv> convs_;
    std::vector<UnetOp> ops_;
    std::vector<UnetTensorShape> shapes_;
};

}  // namespace himalaya::denoise
