#include <himalaya/denoise/unet/tza.h>

#include <himalaya/base/atomic_file.h>
#include <himalaya/base/half.h>
#include <himalaya/base/input_policy.h>

#include <bit>
#include <cstring>
#include <fstream>
#include <unordered_set>

namespace himalaya::denoise {
namespace {

constexpr uint16_t kMagic = 0x41D7;
constexpr uint8_t kMajorVersion = 2;
constexpr uint64_t kAlignment = 64;
constexpr uint32_t kMaxRank = 16;

uint64_t dtype_size(TzaDtype d) {
    return d == TzaDtype::kFloat16 ? 2 : 4;
}

// Bounds-checked little-endian reader over a byte buffer.
class Reader {
public:
    Reader(const std::vector<uint8_t>& bytes, uint64_t pos) : bytes_(bytes), pos_(pos) {}
    [[nodiscard]] bool has(uint64_t n) const { return pos_ <= bytes_.size() && n <= bytes_.size() - pos_; }
    uint64_t read_uint(unsigned size) {
        uint64_t v = 0;
        for (unsigned i = 0; i < size; ++i) v |= uint64_t(bytes_[pos_ + i]) << (8 * i);
        pos_ += size;
        return v;
    }
    std::string read_string(uint64_t n) {
        std::string s(reinterpret_cast<const char*>(bytes_.data() + pos_), n);
        pos_ += n;
        return s;
    }
    [[nodiscard]] uint64_t pos() const { return pos_; }

private:
    const std::vector<uint8_t>& bytes_;
    uint64_t pos_;
};

void put_uint(std::vector<uint8_t>& out, uint64_t v, unsigned size) {
    for (unsigned i = 0; i < size; ++i) out.push_back(uint8_t(v >> (8 * i)));
}

void pad_to(std::vector<uint8_t>& out, uint64_t alignment) {
    while (out.size() % alignment) out.push_back(0);
}

}  // namespace

uint64_t TzaTensor::element_count() const {
    uint64_t n = 1;
    for (uint32_t d : dims) n *= d;
    return n;
}

uint64_t TzaTensor::byte_size() const {
    return element_count() * dtype_size(dtype);
}

Result<TzaArchive> TzaArchive::load(const std::filesystem::path& path) {
    // A regular file within the policy's size, read in one piece of its real size (never "until
    // the end": /dev/zero has none).
    auto size = base::check_input_file(path, base::input_policy().max_weight_bytes, "weights file",
                                       "HIMALAYA_MAX_WEIGHT_BYTES");
    if (!size) {
        if (size.error().code == ErrorCode::kNotFound) {
            return make_error(ErrorCode::kNotFound, "weights file " + path.string() + " does not exist");
        }
        return size.error();
    }
    std::ifstream file(path, std::ios::binary);
    if (!file) return make_error(ErrorCode::kIoError, "cannot open " + path.string());
    std::vector<uint8_t> bytes(*size);
    file.read(reinterpret_cast<char*>(bytes.data()), std::streamsize(bytes.size()));
    if (file.bad() || uint64_t(file.gcount()) != *size) {
        return make_error(ErrorCode::kIoError, "cannot read " + path.string() + " (it changed while being read?)");
    }
    return parse(std::move(bytes), path.string());
}

Result<TzaArchive> TzaArchive::parse(std::vector<uint8_t> bytes, std::string source) {
    auto fail = [&](const std::string& what) {
        return make_error(ErrorCode::kFormatError, source + ": invalid or corrupted TZA file: " + what);
    };
    const uint64_t size = bytes.size();
    Reader header(bytes, 0);
    if (!header.has(12)) return fail("truncated header (" + std::to_string(size) + " bytes)");
    const auto magic = uint16_t(header.read_uint(2));
    if (magic != kMagic) return fail("wrong magic number (not a TZA file)");
    const auto major = uint8_t(header.read_uint(1));
    header.read_uint(1);  // minor version: ignored, as OIDN does
    if (major != kMajorVersion) {
        return fail("unsupported version " + std::to_string(major) + " (only version 2 is supported)");
    }
    const uint64_t table_offset = header.read_uint(8);
    if (table_offset < 12 || table_offset > size) return fail("tensor table offset out of bounds");

    Reader table(bytes, table_offset);
    if (!table.has(4)) return fail("truncated tensor table");
    const uint64_t count = table.read_uint(4);
    TzaArchive archive;
    std::unordered_set<std::string> names;
    for (uint64_t t = 0; t < count; ++t) {
        const std::string which = "tensor " + std::to_string(t);
        if (!table.has(2)) return fail("truncated table entry of " + which);
        const uint64_t name_len = table.read_uint(2);
        if (!table.has(name_len + 1)) return fail("truncated table entry of " + which);
        TzaTensor tensor;
        tensor.name = table.read_string(name_len);
        const std::string label = "tensor '" + base::printable(tensor.name) + "'";
        if (!names.insert(tensor.name).second) return fail("duplicate " + label);
        const uint64_t rank = table.read_uint(1);
        if (rank == 0 || rank > kMaxRank) return fail(label + " has invalid rank " + std::to_string(rank));
        if (!table.has(rank * 4 + rank + 1 + 8)) return fail("truncated table entry of " + label);
        for (uint64_t d = 0; d < rank; ++d) tensor.dims.push_back(uint32_t(table.read_uint(4)));
        tensor.layout = table.read_string(rank);
        const char dtype = char(table.read_uint(1));
        if (dtype == 'f') {
            tensor.dtype = TzaDtype::kFloat32;
        } else if (dtype == 'h') {
            tensor.dtype = TzaDtype::kFloat16;
        } else {
            return fail(label + " has unsupported data type '" + std::string(1, dtype) +
                        "' (only 'f' float32 and 'h' float16)");
        }
        tensor.offset = table.read_uint(8);
        // Overflow-safe size: every dimension is < 2^32 and there are at most 16 of them.
        uint64_t elements = 1;
        for (uint32_t d : tensor.dims) {
            if (d != 0 && elements > (size / dtype_size(tensor.dtype)) / d) {
                return fail(label + " data extends past the end of the file");
            }
            elements *= d;
        }
        const uint64_t bytes_needed = elements * dtype_size(tensor.dtype);
        if (tensor.offset > size || bytes_needed > size - tensor.offset) {
            return fail(label + " data (offset " + std::to_string(tensor.offset) + ", " + std::to_string(bytes_needed) +
                        " bytes) extends past the end of the file (" + std::to_string(size) + " bytes)");
        }
        archive.tensors_.push_back(std::move(tensor));
    }
    archive.bytes_ = std::move(bytes);
    archive.source_ = std::move(source);
    return archive;
}

const TzaTensor* TzaArchive::find(std::string_view name) const {
    for (const TzaTensor& t : tensors_) {
        if (t.name == name) return &t;
    }
    return nullptr;
}

std::vector<float> TzaArchive::read_floats(const TzaTensor& tensor) const {
    const uint64_t n = tensor.element_count();
    std::vector<float> out(n);
    const uint8_t* p = bytes_.data() + tensor.offset;
    if (tensor.dtype == TzaDtype::kFloat16) {
        for (uint64_t i = 0; i < n; ++i) out[i] = base::half_to_float(uint16_t(p[2 * i] | (p[2 * i + 1] << 8)));
    } else {
        for (uint64_t i = 0; i < n; ++i) {
            const uint32_t bits = uint32_t(p[4 * i]) | uint32_t(p[4 * i + 1]) << 8 | uint32_t(p[4 * i + 2]) << 16 |
                                  uint32_t(p[4 * i + 3]) << 24;
            out[i] = std::bit_cast<float>(bits);
        }
    }
    return out;
}

Result<std::vector<uint8_t>> encode_tza(std::span<const TzaWriteTensor> tensors) {
    std::unordered_set<std::string> names;
    for (const TzaWriteTensor& t : tensors) {
        uint64_t n = 1;
        for (uint32_t d : t.dims) n *= d;
        if (t.dims.empty() || t.dims.size() > kMaxRank || t.layout.size() != t.dims.size()) {
            return make_error(ErrorCode::kInvalidArgument,
                              "TZA tensor '" + t.name + "': layout '" + t.layout + "' does not match its rank");
        }
        if (n != t.values.size()) {
            return make_error(ErrorCode::kInvalidArgument, "TZA tensor '" + t.name + "' has " +
                                                               std::to_string(t.values.size()) +
                                                               " values but its shape holds " + std::to_string(n));
        }
        if (t.name.size() > 0xffff || !names.insert(t.name).second) {
            return make_error(ErrorCode::kInvalidArgument, "TZA tensor name '" + t.name + "' is duplicate or too long");
        }
    }
    std::vector<uint8_t> out;
    put_uint(out, kMagic, 2);
    out.push_back(kMajorVersion);
    out.push_back(0);
    put_uint(out, 0, 8);  // table offset, patched below
    std::vector<uint64_t> offsets;
    for (const TzaWriteTensor& t : tensors) {
        pad_to(out, kAlignment);
        offsets.push_back(out.size());
        for (float v : t.values) {
            if (t.dtype == TzaDtype::kFloat16) {
                put_uint(out, base::float_to_half(v), 2);
            } else {
                put_uint(out, std::bit_cast<uint32_t>(v), 4);
            }
        }
    }
    pad_to(out, kAlignment);
    const uint64_t table_offset = out.size();
    put_uint(out, tensors.size(), 4);
    for (size_t i = 0; i < tensors.size(); ++i) {
        const TzaWriteTensor& t = tensors[i];
        put_uint(out, t.name.size(), 2);
        out.insert(out.end(), t.name.begin(), t.name.end());
        out.push_back(uint8_t(t.dims.size()));
        for (uint32_t d : t.dims) put_uint(out, d, 4);
        out.insert(out.end(), t.layout.begin(), t.layout.end());
        out.push_back(t.dtype == TzaDtype::kFloat16 ? 'h' : 'f');
        put_uint(out, offsets[i], 8);
    }
    for (unsigned b = 0; b < 8; ++b) out[4 + b] = uint8_t(table_offset >> (8 * b));
    return out;
}

Status write_tza(const std::filesystem::path& path, std::span<const TzaWriteTensor> tensors) {
    auto bytes = encode_tza(tensors);
    if (!bytes) return bytes.error();
    return base::write_file_atomically(path, [&](const std::filesystem::path& temp) -> Status {
        std::ofstream file(temp, std::ios::binary);
        file.write(reinterpret_cast<const char*>(bytes->data()), std::streamsize(bytes->size()));
        file.close();
        if (!file) return make_error(ErrorCode::kIoError, "cannot write " + path.string());
        return {};
    });
}

}  // namespace himalaya::denoise
