// The oidn backend against the stand-in library of tests/oidn_stub: call order, shared-image
// layouts, parameters, errors, cancellation and a missing library.
#include <himalaya/base/half.h>
#include <himalaya/denoise/oidn_backend.h>

#include <gtest/gtest.h>

#include <dlfcn.h>

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

namespace himalaya::denoise {
using namespace himalaya::base;  // NOLINT(google-build-using-namespace): test code
namespace {

#ifdef HIMALAYA_OIDN_STUB
constexpr const char* kStubPath = HIMALAYA_OIDN_STUB;
#else
constexpr const char* kStubPath = "";
#endif

constexpr uint32_t kW = 8;
constexpr uint32_t kH = 6;

class OidnBackendTest : public ::testing::Test {
protected:
    void SetUp() override {
        if (!*kStubPath) GTEST_SKIP() << "built without the OIDN stub";
        for (const char* flag : {"STUB_FAIL_DEVICE", "STUB_FAIL_COMMIT", "STUB_FAIL_EXECUTE"}) unsetenv(flag);
        setenv(kOidnLibraryEnv, kStubPath, 1);
        stub_ = dlopen(kStubPath, RTLD_NOW | RTLD_LOCAL);
        ASSERT_NE(stub_, nullptr) << dlerror();
        call_log_ = reinterpret_cast<const char* (*)()>(dlsym(stub_, "stub_call_log"));
        reset_ = reinterpret_cast<void (*)()>(dlsym(stub_, "stub_reset"));
        live_objects_ = reinterpret_cast<int (*)()>(dlsym(stub_, "stub_live_objects"));
        ASSERT_TRUE(call_log_ && reset_ && live_objects_);
        reset_();
        color_.resize(size_t(kW) * kH * 4);
        output_.assign(size_t(kW) * kH * 4, -1.0f);
        albedo_.resize(size_t(kW) * kH * 4);
        normal_.resize(size_t(kW) * kH * 4);
        for (size_t i = 0; i < color_.size(); ++i) {
            color_[i] = float(i % 13) * 0.25f;  // exact in float and, halved, in half
            albedo_[i] = float_to_half(0.5f);
            normal_[i] = float_to_half(i % 4 == 2 ? 1.0f : 0.0f);
        }
        request_.color = HostImageView{color_.data(), PixelFormat::kFloat4, kW, kH, 0, 0};
        request_.albedo = HostImageView{albedo_.data(), PixelFormat::kHalf4, kW, kH, 0, 0};
        request_.normal = HostImageView{normal_.data(), PixelFormat::kHalf4, kW, kH, 0, 0};
        request_.output = HostImageView{output_.data(), PixelFormat::kFloat4, kW, kH, 0, 0};
    }
    void TearDown() override {
        if (stub_) dlclose(stub_);
        unsetenv(kOidnLibraryEnv);
        for (const char* flag : {"STUB_FAIL_DEVICE", "STUB_FAIL_COMMIT", "STUB_FAIL_EXECUTE"}) unsetenv(flag);
    }

    std::unique_ptr<DenoiseBackend> create(const DenoiseBackendOptions& options = {}) {
        auto r = create_oidn_backend(options);
        EXPECT_TRUE(r) << r.error().message;
        return r ? std::move(*r) : nullptr;
    }
    std::string log() const { return call_log_(); }
    // True when every line appears in the log, in this order.
    static ::testing::AssertionResult in_order(const std::string& log, const std::vector<std::string>& lines) {
        size_t at = 0;
        for (const std::string& line : lines) {
            const size_t found = log.find(line + "\n", at);
            if (found == std::string::npos) {
                return ::testing::AssertionFailure() << "'" << line << "' missing after offset " << at << " in:\n"
                                                     << log;
            }
            at = found + line.size();
        }
        return ::testing::AssertionSuccess();
    }

    void* stub_ = nullptr;
    const char* (*call_log_)() = nullptr;
    void (*reset_)() = nullptr;
    int (*live_objects_)() = nullptr;
    std::vector<float> color_, output_;
    std::vector<uint16_t> albedo_, normal_;
    DenoiseRequest request_;
};

TEST_F(OidnBackendTest, CallOrderLayoutsAndParameters) {
    DenoiseBackendOptions options;
    options.name = "oidn";
    options.quality = "balanced";
    options.threads = 3;
    options.max_memory_mb = 512;
    auto backend = create(options);
    ASSERT_TRUE(backend);
    EXPECT_EQ(backend->name(), "oidn");
    request_.input_scale = 2.5f;
    std::atomic<bool> cancel{false};
    std::vector<float> progress;
    DenoiseControl control;
    control.cancel = &cancel;
    control.progress = [&](float f) { progress.push_back(f); };
    const Status st = backend->denoise(request_, control);
    ASSERT_TRUE(st) << st.error().message;
    EXPECT_TRUE(
        in_order(log(), {
                            "oidnNewDevice type=0",
                            "oidnSetDeviceInt numThreads=3",
                            "oidnCommitDevice",
                            "oidnGetDeviceError -> 0",
                            "oidnNewFilter RT",
                            "oidnSetSharedFilterImage color format=3 size=8x6 offset=0 pixelStride=16 rowStride=128",
                            "oidnSetSharedFilterImage albedo format=259 size=8x6 offset=0 pixelStride=8 rowStride=64",
                            "oidnSetSharedFilterImage normal format=259 size=8x6 offset=0 pixelStride=8 rowStride=64",
                            "oidnSetSharedFilterImage output format=3 size=8x6 offset=0 pixelStride=16 rowStride=128",
                            "oidnSetFilterBool hdr=1",
                            "oidnSetFilterBool srgb=0",
                            "oidnSetFilterBool cleanAux=1",
                            "oidnSetFilterInt quality=5",
                            "oidnSetFilterFloat inputScale=2.5",
                            "oidnSetFilterInt maxMemoryMB=512",
                            "oidnSetFilterProgressMonitorFunction set",
                            "oidnCommitFilter",
                            "oidnGetDeviceError -> 0",
                            "oidnExecuteFilter",
                            "oidnGetDeviceError -> 0",
                            "oidnSetFilterProgressMonitorFunction cleared",
                        }));
    // The stub writes 0.5 x color in place of a denoised image; alpha is set to 1.
    for (size_t p = 0; p < size_t(kW) * kH; ++p) {
        for (size_t c = 0; c < 3; ++c) EXPECT_EQ(output_[p * 4 + c], 0.5f * color_[p * 4 + c]);
        EXPECT_EQ(output_[p * 4 + 3], 1.0f);
    }
    EXPECT_EQ(progress, (std::vector<float>{0.0f, 0.5f, 1.0f}));

    // Same inputs again: the filter is reused; without aux it is rebuilt.
    reset_();
    ASSERT_TRUE(backend->denoise(request_, {}));
    EXPECT_EQ(log().find("oidnNewFilter"), std::string::npos) << log();
    EXPECT_NE(log().find("oidnSetFilterFloat inputScale=2.5"), std::string::npos);
    EXPECT_EQ(log().find("ProgressMonitorFunction set"), std::string::npos) << "no monitor without a control";
    reset_();
    request_.albedo = {};
    request_.normal = {};
    request_.hdr = false;
    request_.srgb = true;
    request_.clean_aux = false;
    request_.input_scale = std::numeric_limits<float>::quiet_NaN();
    ASSERT_TRUE(backend->denoise(request_, {}));
    EXPECT_TRUE(
        in_order(log(), {"oidnReleaseFilter", "oidnNewFilter RT",
                         "oidnSetSharedFilterImage color format=3 size=8x6 offset=0 pixelStride=16 rowStride=128",
                         "oidnSetFilterBool hdr=0", "oidnSetFilterBool srgb=1", "oidnSetFilterBool cleanAux=0",
                         "oidnSetFilterFloat inputScale=nan"}));
    EXPECT_EQ(log().find("albedo"), std::string::npos);

    backend.reset();
    EXPECT_EQ(live_objects_(), 0) << "filter and device released";
}

TEST_F(OidnBackendTest, HalfOutputAndInPlace) {
    auto backend = create();
    ASSERT_TRUE(backend);
    std::vector<uint16_t> half_out(size_t(kW) * kH * 4 + 64, 0);
    request_.output = HostImageView{half_out.data(), PixelFormat::kHalf4, kW, kH, 8, kW * 8 + 16};
    ASSERT_TRUE(backend->denoise(request_, {}));
    EXPECT_NE(log().find("output format=259 size=8x6 offset=0 pixelStride=8 rowStride=80"), std::string::npos);
    for (uint32_t y = 0; y < kH; ++y) {
        for (uint32_t x = 0; x < kW; ++x) {
            for (uint32_t c = 0; c < 3; ++c)
                EXPECT_EQ(request_.output.load(x, y, c), 0.5f * request_.color.load(x, y, c));
        }
    }

    const std::vector<float> original = color_;
    request_.output = request_.color;
    ASSERT_TRUE(backend->denoise(request_, {}));
    for (size_t p = 0; p < size_t(kW) * kH; ++p) {
        for (size_t c = 0; c < 3; ++c) EXPECT_EQ(color_[p * 4 + c], 0.5f * original[p * 4 + c]);
    }
}

TEST_F(OidnBackendTest, ErrorsCarryOidnsMessage) {
    auto backend = create();
    ASSERT_TRUE(backend);
    setenv("STUB_FAIL_COMMIT", "1", 1);
    Status st = backend->denoise(request_, {});
    ASSERT_FALSE(st);
    EXPECT_EQ(st.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(st.error().message.find("stub: commit failed on request (STUB_FAIL_COMMIT)"), std::string::npos)
        << st.error().message;
    EXPECT_NE(st.error().message.find("INVALID_OPERATION"), std::string::npos);
    EXPECT_EQ(log().find("oidnExecuteFilter"), std::string::npos) << "no execute after a failed commit";
    unsetenv("STUB_FAIL_COMMIT");

    setenv("STUB_FAIL_EXECUTE", "1", 1);
    st = backend->denoise(request_, {});
    ASSERT_FALSE(st);
    EXPECT_EQ(st.error().code, ErrorCode::kUnsupported);
    EXPECT_NE(st.error().message.find("stub: out of memory on request (STUB_FAIL_EXECUTE)"), std::string::npos)
        << st.error().message;
    unsetenv("STUB_FAIL_EXECUTE");

    ASSERT_TRUE(backend->denoise(request_, {})) << "a failed job leaves the backend usable";

    setenv("STUB_FAIL_DEVICE", "1", 1);
    auto failed = create_oidn_backend({});
    ASSERT_FALSE(failed);
    EXPECT_EQ(failed.error().code, ErrorCode::kUnsupported);
    EXPECT_NE(failed.error().message.find("stub: no supported device (STUB_FAIL_DEVICE)"), std::string::npos)
        << failed.error().message;
}

TEST_F(OidnBackendTest, ProgressMonitorCancels) {
    auto backend = create();
    ASSERT_TRUE(backend);
    std::atomic<bool> cancel{false};
    DenoiseControl control;
    control.cancel = &cancel;
    control.progress = [&](float) { cancel = true; };
    Status st = backend->denoise(request_, control);
    ASSERT_FALSE(st);
    EXPECT_EQ(st.error().code, ErrorCode::kCancelled);
    EXPECT_EQ(output_[0], -1.0f) << "the stub stopped before writing";
    EXPECT_NE(log().find("oidnSetFilterProgressMonitorFunction cleared"), std::string::npos);

    reset_();
    st = backend->denoise(request_, control);  // still cancelled: nothing reaches OIDN's execute
    ASSERT_FALSE(st);
    EXPECT_EQ(st.error().code, ErrorCode::kCancelled);
    EXPECT_EQ(log().find("oidnExecuteFilter"), std::string::npos);
}

TEST_F(OidnBackendTest, InvalidRequestNeverReachesOidn) {
    auto backend = create();
    ASSERT_TRUE(backend);
    reset_();
    request_.albedo.width = 4;
    const Status st = backend->denoise(request_, {});
    ASSERT_FALSE(st);
    EXPECT_EQ(st.error().code, ErrorCode::kInvalidArgument);
    EXPECT_EQ(st.error().message, "albedo is 4x6 but color is 8x6");
    EXPECT_EQ(log(), "");
}

TEST_F(OidnBackendTest, UnknownQualityIsRejected) {
    DenoiseBackendOptions options;
    options.quality = "best";
    auto r = create_oidn_backend(options);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
}

TEST(OidnBackendLibrary, MissingLibraryOrSymbolsIsNotFound) {
    setenv(kOidnLibraryEnv, "/nonexistent/libOpenImageDenoise.so.2", 1);
    auto r = create_oidn_backend({});
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
    EXPECT_EQ(
        r.error().message.rfind("OIDN not available: /nonexistent/libOpenImageDenoise.so.2 not found (dlopen: ", 0), 0u)
        << r.error().message;

    setenv(kOidnLibraryEnv, "libm.so.6", 1);  // loads, but is not OIDN
    r = create_oidn_backend({});
    unsetenv(kOidnLibraryEnv);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
    EXPECT_NE(r.error().message.find("lacks oidnNewDevice"), std::string::npos) << r.error().message;
}

}  // namespace
}  // namespace himalaya::denoise
