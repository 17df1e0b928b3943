#include <himalaya/base/atomic_file.h>

#include <unistd.h>

#include <array>
#include <atomic>
#include <csignal>
#include <cstdint>
#include <cstring>
#include <exception>
#include <string>
#include <system_error>

namespace himalaya::base {

namespace {

std::filesystem::path temp_path_for(const std::filesystem::path& dest) {
    static std::atomic<uint64_t> counter{0};
    const uint64_t n = counter.fetch_add(1, std::memory_order_relaxed);
    const std::string name =
        "." + dest.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(n);
    return dest.parent_path() / name;
}

void remove_quietly(const std::filesystem::path& path) {
    std::error_code ec;
    std::filesystem::remove(path, ec);
}

// Temporary files that a signal handler removes: fixed slots, so the handler needs no allocation
// or lock (async-signal-safe: atomics that are lock-free, unlink). A path too long for a slot, or
// a write while every slot is taken, is simply not registered.
constexpr size_t kSlots = 64;
constexpr size_t kSlotPath = 4096;
struct TempSlot {
    std::atomic<int> state{0};  // 0 free, 1 being filled or cleared, 2 holds a path
    std::array<char, kSlotPath> path{};
};
std::array<TempSlot, kSlots> g_slots;
static_assert(std::atomic<int>::is_always_lock_free);

int register_temp(const std::filesystem::path& temp) {
    const std::string& text = temp.native();
    if (text.size() >= kSlotPath) return -1;
    for (size_t i = 0; i < kSlots; ++i) {
        int expected = 0;
        if (g_slots[i].state.compare_exchange_strong(expected, 1, std::memory_order_acquire)) {
            std::memcpy(g_slots[i].path.data(), text.c_str(), text.size() + 1);
            g_slots[i].state.store(2, std::memory_order_release);
            return int(i);
        }
    }
    return -1;
}

void unregister_temp(int slot) {
    if (slot < 0) return;
    g_slots[size_t(slot)].state.store(1, std::memory_order_release);
    g_slots[size_t(slot)].path[0] = '\0';
    g_slots[size_t(slot)].state.store(0, std::memory_order_release);
}

struct sigaction g_previous_int {};
struct sigaction g_previous_term {};

extern "C" void remove_temps_and_reraise(int sig) {
    for (TempSlot& slot : g_slots) {
        if (slot.state.load(std::memory_order_acquire) == 2) ::unlink(slot.path.data());
    }
    sigaction(sig, sig == SIGINT ? &g_previous_int : &g_previous_term, nullptr);
    ::raise(sig);
}

// Runs `writer` on `temp` (registered for signal cleanup), turning exceptions into errors.
Status run_writer(const std::filesystem::path& dest, const std::filesystem::path& temp, const FileWriter& writer) {
    const std::string shown = dest.string();
    Status written;
    try {
        written = writer(temp);
    } catch (const std::exception& e) {
        written = make_error(ErrorCode::kInternal, "cannot write '" + shown + "': " + e.what());
    } catch (...) {
        written = make_error(ErrorCode::kInternal, "cannot write '" + shown + "': unknown exception");
    }
    if (!written) return written;
    std::error_code ec;
    if (!std::filesystem::exists(temp, ec)) {
        return make_error(ErrorCode::kInternal, "cannot write '" + shown + "': the writer produced no file");
    }
    return {};
}

Status check_destination(const std::filesystem::path& dest) {
    const std::string shown = dest.string();
    if (dest.empty() || !dest.has_filename()) {
        return make_error(ErrorCode::kInvalidArgument, "cannot write '" + shown + "': not a file name");
    }
    std::error_code ec;
    if (std::filesystem::is_directory(dest, ec)) {
        return make_error(ErrorCode::kInvalidArgument, "cannot write '" + shown + "': it is a folder");
    }
    const std::filesystem::path folder = dest.has_parent_path() ? dest.parent_path() : std::filesystem::path(".");
    if (!std::filesystem::is_directory(folder, ec)) {
        return make_error(ErrorCode::kNotFound,
                          "cannot write '" + shown + "': folder '" + folder.string() + "' does not exist");
    }
    return {};
}

}  // namespace

Status write_file_atomically(const std::filesystem::path& dest, const FileWriter& writer) {
    FileBatch batch;
    HIMALAYA_TRY(batch.write(dest, writer));
    return batch.commit();
}

FileBatch::~FileBatch() {
    for (const Staged& s : staged_) {
        remove_quietly(s.temp);
        unregister_temp(s.slot);
    }
}

Status FileBatch::write(const std::filesystem::path& dest, const FileWriter& writer) {
    if (Status st = check_destination(dest); !st) {
        failed_ = true;
        return st;
    }
    Staged staged{temp_path_for(dest), dest, -1};
    staged.slot = register_temp(staged.temp);
    if (Status st = run_writer(dest, staged.temp, writer); !st) {
        remove_quietly(staged.temp);
        unregister_temp(staged.slot);
        failed_ = true;
        return st;
    }
    staged_.push_back(std::move(staged));
    return {};
}

Status FileBatch::commit() {
    if (failed_) {
        return make_error(ErrorCode::kInvalidOperation, "an output failed to write; nothing was committed");
    }
    while (!staged_.empty()) {
        Staged s = std::move(staged_.front());
        staged_.erase(staged_.begin());
        std::error_code ec;
        std::filesystem::rename(s.temp, s.dest, ec);
        unregister_temp(s.slot);
        if (ec) {
            remove_quietly(s.temp);
            failed_ = true;
            return make_error(ErrorCode::kIoError, "cannot write '" + s.dest.string() + "': " + ec.message());
        }
    }
    return {};
}

void remove_temporary_files_on_signals() {
    static std::atomic<bool> installed{false};
    if (installed.exchange(true)) return;
    struct sigaction action {};
    action.sa_handler = &remove_temps_and_reraise;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESETHAND;
    sigaction(SIGINT, &action, &g_previous_int);
    sigaction(SIGTERM, &action, &g_previous_term);
}

}  // namespace himalaya::base
