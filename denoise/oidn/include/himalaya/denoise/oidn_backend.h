#pragma once
// Backend "oidn": Intel Open Image Denoise 2.x, loaded at run time with dlopen so Himalaya neither
// links against it nor needs its headers. The library is `libOpenImageDenoise.so.2` on the loader's
// search path, or the file named by the environment variable HIMALAYA_OIDN_LIBRARY (tests point it
// at a stand-in).
//
// The request's views are passed to OIDN as shared images, in place (4-channel formats through a
// larger pixel stride), so no pixel is copied. One OIDN device lives as long as the backend; the
// "RT" filter is created on the first job and kept while the set of inputs (albedo, normal) stays
// the same, so later jobs only re-set images and parameters and re-commit (cheap in OIDN).
// OIDN writes RGB only; a 4-channel output then gets alpha 1 (as HostImageView::store does).
// Every error OIDN reports after commit or execute becomes an Error carrying OIDN's message.
// Progress is forwarded to DenoiseControl::progress; a set DenoiseControl::cancel makes the
// progress monitor return false, and the job returns kCancelled.
//
// Threading: one job at a time per object (DenoiseBackend's rule). OIDN keeps errors per thread,
// so each job queries them on the thread that made the calls.
#include <himalaya/denoise/denoise_backend.h>

#include <memory>

namespace himalaya::denoise {

// Environment variable naming the OIDN library file to load instead of libOpenImageDenoise.so.2.
inline constexpr const char* kOidnLibraryEnv = "HIMALAYA_OIDN_LIBRARY";

// Loads OIDN and creates and commits its default device. options.quality maps to OIDN's quality
// (fast 4, balanced 5, high 6), options.threads > 0 to the device's "numThreads", options
// .max_memory_mb > 0 to the filter's "maxMemoryMB"; options.weights is not used. kNotFound
// "OIDN not available: ..." when the library or one of its entry points is missing; the OIDN
// error (mapped to an ErrorCode) when the device cannot be created; kInvalidArgument for an
// unknown quality.
[[nodiscard]] Result<std::unique_ptr<DenoiseBackend>> create_oidn_backend(const DenoiseBackendOptions& options);

}  // namespace himalaya::denoise
