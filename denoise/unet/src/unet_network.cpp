#include <himalaya/denoise/unet/unet_network.h>

#include <array>
#include <optional>

namespace himalaya::denoise {
namespace {

std::string shape_text(const std::vector<uint32_t>& dims) {
    std::string s;
    for (size_t i = 0; i < dims.size(); ++i) s += (i ? "x" : "") + std::to_string(dims[i]);
    return s;
}

// Known channel signatures (output channels of every conv, in program order).
struct KnownModel {
    UnetArchitecture arch;
    const char* name;
    std::vector<uint32_t> outs;
};

const std::vector<KnownModel>& known_models() {
    static const std::vector<KnownModel> models = {
        {UnetArchitecture::kUnet, "unet", {32, 32, 48, 64, 80, 96, 96, 112, 112, 96, 96, 64, 64, 64, 32, 3}},
        {UnetArchitecture::kUnet, "unet_small", {32, 32, 32, 32, 32, 32, 32, 64, 64, 64, 64, 64, 32, 32, 32, 3}},
        {UnetArchitecture::kUnetLarge,
         "unet_large",
         {64, 64, 96, 96, 128, 128, 192, 192, 256, 256, 192, 192, 128, 128, 96, 96, 64, 64, 3}},
        {UnetArchitecture::kUnetLarge,
         "unet_xl",
         {96, 96, 128, 128, 192, 192, 256, 256, 384, 384, 256, 256, 192, 192, 128, 128, 96, 96, 3}},
    };
    return models;
}

}  // namespace

Result<UnetNetwork> UnetNetwork::from_archive(const TzaArchive& archive) {
    UnetNetwork net;
    net.source_ = archive.source();
    net.architecture_ = archive.find("enc_conv1b.weight") ? UnetArchitecture::kUnetLarge : UnetArchitecture::kUnet;
    std::optional<Error> error;
    auto fail = [&](const std::string& what) {
        if (!error)
            error = make_error(ErrorCode::kFormatError, archive.source() + ": not usable UNet weights: " + what);
        return 0;
    };

    const TzaTensor* first =
        archive.find(net.architecture_ == UnetArchitecture::kUnet ? "enc_conv0.weight" : "enc_conv1a.weight");
    if (!first) {
        return make_error(ErrorCode::kFormatError, archive.source() +
                                                       ": not usable UNet weights: no tensor 'enc_conv0.weight' "
                                                       "(unet) or 'enc_conv1a.weight' (unet_large)");
    }
    if (first->dims.size() != 4) {
        return make_error(ErrorCode::kFormatError, archive.source() + ": not usable UNet weights: tensor '" +
                                                       first->name + "' has shape " + shape_text(first->dims));
    }
    const uint32_t input_channels = first->dims[1];
    if (input_channels != 3 && input_channels != 6 && input_channels != 9) {
        return make_error(ErrorCode::kFormatError, archive.source() +
                                                       ": not usable UNet weights: " + std::to_string(input_channels) +
                                                       " input channels (expected 3, 6 or 9)");
    }
    net.shapes_.push_back({input_channels, 1});

    auto add = [&](UnetOp op, UnetTensorShape shape) {
        net.ops_.push_back(op);
        net.shapes_.push_back(shape);
        return int(net.shapes_.size() - 1);
    };
    auto conv = [&](const std::string& name, int src) -> int {
        if (error) return 0;
        const UnetTensorShape in = net.shapes_[size_t(src)];
        const TzaTensor* w = archive.find(name + ".weight");
        const TzaTensor* b = archive.find(name + ".bias");
        if (!w) return fail("missing tensor '" + name + ".weight'");
        if (!b) return fail("missing tensor '" + name + ".bias'");
        if (w->dims.size() != 4 || w->dims[2] != 3 || w->dims[3] != 3 || w->layout != "oihw") {
            return fail("tensor '" + w->name + "' has shape " + shape_text(w->dims) + " layout '" + w->layout +
                        "' (expected Ox" + std::to_string(in.channels) + "x3x3, 'oihw')");
        }
        if (w->dims[1] != in.channels) {
            return fail("tensor '" + w->name + "' has " + std::to_string(w->dims[1]) + " input channels but " +
                        std::to_string(in.channels) + " reach it");
        }
        if (w->dims[0] == 0) return fail("tensor '" + w->name + "' has 0 output channels");
        if (b->dims.size() != 1 || b->dims[0] != w->dims[0]) {
            return fail("tensor '" + b->name + "' has shape " + shape_text(b->dims) + " (expected " +
                        std::to_string(w->dims[0]) + ")");
        }
        UnetConv c;
        c.name = name;
        c.in_channels = w->dims[1];
        c.out_channels = w->dims[0];
        c.weights = archive.read_floats(*w);
        c.bias = archive.read_floats(*b);
        net.convs_.push_back(std::move(c));
        return add({UnetOp::Kind::kConv, src, -1, int(net.convs_.size() - 1)}, {w->dims[0], in.scale});
    };
    auto pool = [&](int src) {
        if (error) return 0;
        const UnetTensorShape in = net.shapes_[size_t(src)];
        return add({UnetOp::Kind::kPool, src, -1, -1}, {in.channels, in.scale * 2});
    };
    auto upsample = [&](int src) {
        if (error) return 0;
        const UnetTensorShape in = net.shapes_[size_t(src)];
        return add({UnetOp::Kind::kUpsample, src, -1, -1}, {in.channels, in.scale / 2});
    };
    auto concat = [&](int up, int skip) {
        if (error) return 0;
        const UnetTensorShape a = net.shapes_[size_t(up)];
        const UnetTensorShape b = net.shapes_[size_t(skip)];
        return add({UnetOp::Kind::kConcat, up, skip, -1}, {a.channels + b.channels, a.scale});
    };

    const int input = 0;
    int x = 0;
    if (net.architecture_ == UnetArchitecture::kUnet) {
        x = conv("enc_conv0", input);
        const int pool1 = pool(conv("enc_conv1", x));
        const int pool2 = pool(conv("enc_conv2", pool1));
        const int pool3 = pool(conv("enc_conv3", pool2));
        x = pool(conv("enc_conv4", pool3));
        x = conv("enc_conv5b", conv("enc_conv5a", x));
        x = conv("dec_conv4b", conv("dec_conv4a", concat(upsample(x), pool3)));
        x = conv("dec_conv3b", conv("dec_conv3a", concat(upsample(x), pool2)));
        x = conv("dec_conv2b", conv("dec_conv2a", concat(upsample(x), pool1)));
        x = conv("dec_conv1b", conv("dec_conv1a", concat(upsample(x), input)));
        x = conv("dec_conv0", x);
    } else {
        const int pool1 = pool(conv("enc_conv1b", conv("enc_conv1a", input)));
        const int pool2 = pool(conv("enc_conv2b", conv("enc_conv2a", pool1)));
        const int pool3 = pool(conv("enc_conv3b", conv("enc_conv3a", pool2)));
        x = pool(conv("enc_conv4b", conv("enc_conv4a", pool3)));
        x = conv("enc_conv5b", conv("enc_conv5a", x));
        x = conv("dec_conv4b", conv("dec_conv4a", concat(upsample(x), pool3)));
        x = conv("dec_conv3b", conv("dec_conv3a", concat(upsample(x), pool2)));
        x = conv("dec_conv2b", conv("dec_conv2a", concat(upsample(x), pool1)));
        x = conv("dec_conv1c", conv("dec_conv1b", conv("dec_conv1a", concat(upsample(x), input))));
    }
    if (error) return *error;
    if (net.convs_.back().out_channels != 3) {
        return make_error(ErrorCode::kFormatError, archive.source() + ": not usable UNet weights: last layer '" +
                                                       net.convs_.back().name + "' has " +
                                                       std::to_string(net.convs_.back().out_channels) +
                                                       " output channels (expected 3)");
    }

    std::vector<uint32_t> outs;
    for (const UnetConv& c : net.convs_) outs.push_back(c.out_channels);
    const bool large = net.architecture_ == UnetArchitecture::kUnetLarge;
    net.model_name_ = large ? "unet_large (custom)" : "unet (custom)";
    for (const KnownModel& m : known_models()) {
        if (m.arch == net.architecture_ && m.outs == outs) net.model_name_ = m.name;
    }
    return net;
}

Result<UnetNetwork> UnetNetwork::load(const std::filesystem::path& path) {
    auto archive = TzaArchive::load(path);
    if (!archive) return archive.error();
    return from_archive(*archive);
}

uint32_t UnetNetwork::receptive_field() const {
    // 1 + 2 * scale per 3x3 conv + scale per 2x2 pool, scales relative to the input.
    uint32_t field = 1;
    for (size_t i = 0; i < ops_.size(); ++i) {
        const uint32_t scale = shapes_[size_t(ops_[i].src0)].scale;
        if (ops_[i].kind == UnetOp::Kind::kConv) field += 2 * scale;
        if (ops_[i].kind == UnetOp::Kind::kPool) field += scale;
    }
    return field;
}

uint32_t UnetNetwork::tile_overlap() const {
    const uint32_t half = (receptive_field() + 1) / 2;
    return (half + 15) / 16 * 16;
}

double UnetNetwork::macs_per_pixel() const {
    double macs = 0;
    for (const UnetOp& op : ops_) {
        if (op.kind != UnetOp::Kind::kConv) continue;
        const UnetConv& c = convs_[size_t(op.conv)];
        const double scale = shapes_[size_t(op.src0)].scale;
        macs += double(c.out_channels) * c.in_channels * 9.0 / (scale * scale);
    }
    return macs;
}

double UnetNetwork::flops(uint32_t padded_width, uint32_t padded_height) const {
    return 2.0 * macs_per_pixel() * double(padded_width) * double(padded_height);
}

uint64_t UnetNetwork::weight_bytes() const {
    uint64_t bytes = 0;
    for (const UnetConv& c : convs_) bytes += (c.weights.size() + c.bias.size()) * sizeof(float);
    return bytes;
}

}  // namespace himalaya::denoise
