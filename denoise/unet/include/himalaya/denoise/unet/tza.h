#pragma once
// TZA ("tensor archive"), the weights format of Open Image Denoise: a little-endian header, 64-byte
// aligned raw tensor blobs and a table of named tensors (format in docs/unet.md). Used for network
// weights (layouts "oihw" and "x") and training datasets (layout "hwc").
//
// Threading: a TzaArchive is immutable after loading; concurrent reads are safe.
#include <himalaya/base/result.h>

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace himalaya::denoise {

// Element type of a stored tensor. Readers widen both to float exactly.
enum class TzaDtype { kFloat32, kFloat16 };

// One table entry. `offset` is the absolute file offset of its data, already bounds-checked.
struct TzaTensor {
    std::string name;
    std::vector<uint32_t> dims;  // outermost first (row-major)
    std::string layout;          // one char per dimension, e.g. "oihw", "x", "hwc"
    TzaDtype dtype = TzaDtype::kFloat32;
    uint64_t offset = 0;

    [[nodiscard]] uint64_t element_count() const;
    [[nodiscard]] uint64_t byte_size() const;
};

// A parsed archive holding the file's bytes. Every offset, size and string is validated when it is
// parsed, so lookups and reads never leave the buffer.
class TzaArchive {
public:
    // Reads and parses a file. kNotFound / kIoError for a missing or unreadable file, kFormatError
    // (naming the file and what is wrong) for a corrupt, truncated or unsupported one.
    [[nodiscard]] static Result<TzaArchive> load(const std::filesystem::path& path);
    // Parses bytes already in memory; `source` names them in error messages.
    [[nodiscard]] static Result<TzaArchive> parse(std::vector<uint8_t> bytes, std::string source);

    [[nodiscard]] const std::vector<TzaTensor>& tensors() const { return tensors_; }
    // The tensor called `name`, or nullptr. Names are unique within an archive.
    [[nodiscard]] const TzaTensor* find(std::string_view name) const;
    // The tensor's elements widened to float, in stored (row-major) order.
    [[nodiscard]] std::vector<float> read_floats(const TzaTensor& tensor) const;
    [[nodiscard]] const std::string& source() const { return source_; }

private:
    std::vector<uint8_t> bytes_;
    std::vector<TzaTensor> tensors_;
    std::string source_;
};

// A tensor to write: values are converted to `dtype` (fp16 rounds to nearest even).
struct TzaWriteTensor {
    std::string name;
    std::vector<uint32_t> dims;
    std::string layout;
    TzaDtype dtype = TzaDtype::kFloat16;
    std::span<const float> values;  // prod(dims) elements
};

// Writes a TZA version 2.0 file exactly as OIDN's writer lays it out, atomically (temp + rename).
// kInvalidArgument for inconsistent tensors (layout length, value count, duplicate or long names).
[[nodiscard]] Status write_tza(const std::filesystem::path& path, std::span<const TzaWriteTensor> tensors);
// The same bytes, in memory.
[[nodiscard]] Result<std::vector<uint8_t>> encode_tza(std::span<const TzaWriteTensor> tensors);

}  // namespace himalaya::denoise
