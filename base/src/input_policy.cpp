#include <himalaya/base/input_policy.h>

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <mutex>
#include <system_error>

namespace himalaya::base {

namespace {

std::mutex& policy_mutex() {
    static std::mutex mutex;
    return mutex;
}

InputPolicy& policy_storage() {
    static InputPolicy policy;
    return policy;
}

}  // namespace

InputPolicy input_policy() {
    const std::lock_guard lock(policy_mutex());
    return policy_storage();
}

void set_input_policy(const InputPolicy& policy) {
    const std::lock_guard lock(policy_mutex());
    policy_storage() = policy;
}

Status apply_policy_environment(InputPolicy& policy) {
    const struct {
        const char* name;
        uint64_t* value;
    } vars[] = {{"HIMALAYA_MAX_FILE_BYTES", &policy.max_file_bytes},
                {"HIMALAYA_MAX_IMAGE_SIDE", &policy.max_image_side},
                {"HIMALAYA_MAX_IMAGE_PIXELS", &policy.max_image_pixels},
                {"HIMALAYA_MAX_PIXELS_PER_BYTE", &policy.max_pixels_per_byte},
                {"HIMALAYA_SMALL_IMAGE_PIXELS", &policy.small_image_pixels},
                {"HIMALAYA_MAX_ACCESSOR_COUNT", &policy.max_accessor_count},
                {"HIMALAYA_MAX_SCENE_VERTICES", &policy.max_scene_vertices},
                {"HIMALAYA_MAX_WEIGHT_BYTES", &policy.max_weight_bytes}};
    for (const auto& var : vars) {
        const char* text = std::getenv(var.name);
        if (text == nullptr || *text == '\0') continue;
        const std::string_view s(text);
        uint64_t value = 0;
        const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
        if (ec != std::errc() || end != s.data() + s.size() || value == 0) {
            return make_error(ErrorCode::kInvalidArgument,
                              std::string(var.name) + " must be a positive integer, not '" + printable(s) + "'");
        }
        *var.value = value;
    }
    return {};
}

Result<uint64_t> check_input_file(const std::filesystem::path& path, uint64_t max_bytes, std::string_view what,
                                  std::string_view limit_name) {
    const std::string quoted = "'" + printable(path.string()) + "'";
    const std::string shown = what.empty() ? quoted : std::string(what) + " " + quoted;
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) {
        const int error = errno;
        const ErrorCode code = (error == ENOENT || error == ENOTDIR) ? ErrorCode::kNotFound : ErrorCode::kIoError;
        return make_error(code,
                          "cannot open " + shown + ": " + std::error_code(error, std::generic_category()).message());
    }
    if (S_ISDIR(st.st_mode)) return make_error(ErrorCode::kIoError, "cannot open " + shown + ": it is a folder");
    if (!S_ISREG(st.st_mode)) {
        const char* kind = S_ISFIFO(st.st_mode)   ? "a FIFO"
                           : S_ISCHR(st.st_mode)  ? "a character device"
                           : S_ISBLK(st.st_mode)  ? "a block device"
                           : S_ISSOCK(st.st_mode) ? "a socket"
                                                  : "not a regular file";
        return make_error(ErrorCode::kIoError,
                          "cannot open " + shown + ": it is " + kind + " (only regular files are read)");
    }
    const auto size = uint64_t(st.st_size);
    if (size > max_bytes) {
        return make_error(ErrorCode::kFormatError, "cannot read " + shown + ": it is " + std::to_string(size) +
                                                       " bytes, more than the limit of " + std::to_string(max_bytes) +
                                                       " (raise it with " + std::string(limit_name) + ")");
    }
    return size;
}

Status check_image_size(uint64_t width, uint64_t height, uint64_t file_bytes, const InputPolicy& policy) {
    const std::string dims = "image size " + std::to_string(width) + "x" + std::to_string(height);
    if (width == 0 || height == 0) return make_error(ErrorCode::kFormatError, dims + " is empty");
    if (width > policy.max_image_side || height > policy.max_image_side) {
        return make_error(ErrorCode::kFormatError, dims + " exceeds the limit of " +
                                                       std::to_string(policy.max_image_side) +
                                                       " pixels a side (HIMALAYA_MAX_IMAGE_SIDE)");
    }
    const uint64_t pixels = width * height;  // both <= max_image_side; see the overflow guard below
    if (height > UINT64_MAX / width || pixels > policy.max_image_pixels) {
        return make_error(ErrorCode::kFormatError, dims + " exceeds the limit of " +
                                                       std::to_string(policy.max_image_pixels) +
                                                       " pixels (HIMALAYA_MAX_IMAGE_PIXELS)");
    }
    if (pixels > policy.small_image_pixels && (file_bytes == 0 || pixels / file_bytes >= policy.max_pixels_per_byte)) {
        return make_error(ErrorCode::kFormatError, dims + " is more than " +
                                                       std::to_string(policy.max_pixels_per_byte) +
                                                       " pixels per byte of a " + std::to_string(file_bytes) +
                                                       "-byte file: the header claims data the file does not hold "
                                                       "(HIMALAYA_MAX_PIXELS_PER_BYTE)");
    }
    return {};
}

Status check_inside_folder(const std::filesystem::path& file, const std::filesystem::path& folder, std::string_view uri,
                           const InputPolicy& policy) {
    if (policy.allow_paths_outside_scene) return {};
    std::error_code ec;
    const std::filesystem::path base = std::filesystem::weakly_canonical(folder.empty() ? "." : folder, ec);
    if (ec) return make_error(ErrorCode::kIoError, "cannot resolve folder '" + printable(folder.string()) + "'");
    const std::filesystem::path target = std::filesystem::weakly_canonical(file, ec);
    if (ec) return make_error(ErrorCode::kIoError, "cannot resolve '" + printable(std::string(uri)) + "'");
    const auto [b, t] = std::mismatch(base.begin(), base.end(), target.begin(), target.end());
    if (b != base.end() || t == target.end()) {
        return make_error(ErrorCode::kInvalidArgument,
                          "'" + printable(std::string(uri)) +
                              "' lies outside the scene's folder (pass --allow-absolute-paths to read it)");
    }
    return {};
}

std::string printable(std::string_view text) {
    std::string out;
    out.reserve(text.size());
    for (size_t i = 0; i < text.size(); ++i) {
        const auto c = static_cast<unsigned char>(text[i]);
        const bool c0 = c < 0x20 || c == 0x7f;
        // U+0080..U+009F encoded (C2 80..C2 9F): C1 controls, U+009B is CSI.
        const bool c1_utf8 = c == 0xc2 && i + 1 < text.size() && static_cast<unsigned char>(text[i + 1]) >= 0x80 &&
                             static_cast<unsigned char>(text[i + 1]) <= 0x9f;
        // A raw C1 byte outside any UTF-8 sequence.
        const bool c1_raw = c >= 0x80 && c <= 0x9f && (i == 0 || static_cast<unsigned char>(text[i - 1]) < 0x80);
        if (c1_utf8) ++i;
        out += c0 || c1_utf8 || c1_raw ? '?' : char(c);
    }
    return out;
}

}  // namespace himalaya::base
