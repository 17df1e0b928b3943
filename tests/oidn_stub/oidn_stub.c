/* A stand-in for Intel Open Image Denoise 2.x, for the tests of the "oidn" backend.
 *
 * It implements the C entry points the backend loads, with OIDN's signatures, and:
 * - records every call, one line each, readable with stub_call_log() (stub_reset() clears it);
 * - keeps OIDN's error model: the first error per device is stored until oidnGetDeviceError;
 * - checks at commit that images are present, equally sized and that strides hold a pixel/row;
 * - on execute, calls the progress monitor (0, 0.5, 1; false cancels) and writes
 *   output = 0.5 * color, reading and writing through the given formats and strides;
 * - fails on request: STUB_FAIL_DEVICE=1 (no device), STUB_FAIL_COMMIT=1, STUB_FAIL_EXECUTE=1.
 * Single-threaded use only, like the tests. */
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum {
    kErrorNone = 0,
    kErrorInvalidOperation = 3,
    kErrorOutOfMemory = 4,
    kErrorUnsupportedHardware = 5,
    kErrorCancelled = 6,
};
enum { kFormatFloat3 = 3, kFormatHalf3 = 0x103 };

typedef bool (*ProgressMonitor)(void* user, double n);

typedef struct StubImage {
    bool set;
    unsigned char* ptr;
    int format;
    size_t width, height, offset, pixel_stride, row_stride;
} StubImage;

typedef struct StubDevice {
    int error;
    char message[256];
} StubDevice;

typedef struct StubFilter {
    StubDevice* device;
    StubImage color, albedo, normal, output;
    bool hdr, srgb, clean_aux;
    int quality;
    float input_scale;
    bool committed;
    ProgressMonitor monitor;
    void* monitor_user;
} StubFilter;

static char g_log[1 << 16];
static size_t g_log_length;
static int g_global_error;
static char g_global_message[256];
static int g_live_objects;

static void log_call(const char* format, ...) {
    va_list args;
    va_start(args, format);
    const size_t room = sizeof(g_log) - g_log_length;
    const int n = vsnprintf(g_log + g_log_length, room, format, args);
    va_end(args);
    if (n > 0 && (size_t)n + 1 < room) {
        g_log_length += (size_t)n;
        g_log[g_log_length++] = '\n';
        g_log[g_log_length] = '\0';
    }
}

static bool env_flag(const char* name) {
    const char* v = getenv(name);
    return v != NULL && strcmp(v, "1") == 0;
}

static void set_error(StubDevice* device, int code, const char* message) {
    int* error = device ? &device->error : &g_global_error;
    char* text = device ? device->message : g_global_message;
    if (*error != kErrorNone) return; /* keep the first one */
    *error = code;
    snprintf(text, 256, "%s", message);
}

/* Test-side entry points. */
const char* stub_call_log(void) {
    return g_log;
}
void stub_reset(void) {
    g_log_length = 0;
    g_log[0] = '\0';
    g_global_error = kErrorNone;
}
int stub_live_objects(void) {
    return g_live_objects;
}

/* Device. */
void* oidnNewDevice(int type) {
    log_call("oidnNewDevice type=%d", type);
    if (env_flag("STUB_FAIL_DEVICE")) {
        set_error(NULL, kErrorUnsupportedHardware, "stub: no supported device (STUB_FAIL_DEVICE)");
        return NULL;
    }
    StubDevice* device = calloc(1, sizeof(StubDevice));
    ++g_live_objects;
    return device;
}

void oidnSetDeviceInt(void* device, const char* name, int value) {
    (void)device;
    log_call("oidnSetDeviceInt %s=%d", name, value);
}

void oidnCommitDevice(void* device) {
    (void)device;
    log_call("oidnCommitDevice");
}

int oidnGetDeviceError(void* handle, const char** message) {
    StubDevice* device = handle;
    int* error = device ? &device->error : &g_global_error;
    const char* text = device ? device->message : g_global_message;
    const int code = *error;
    log_call("oidnGetDeviceError -> %d", code);
    if (message) *message = code != kErrorNone ? text : NULL;
    *error = kErrorNone;
    return code;
}

void oidnReleaseDevice(void* device) {
    log_call("oidnReleaseDevice");
    if (device) {
        free(device);
        --g_live_objects;
    }
}

/* Filter. */
void* oidnNewFilter(void* device, const char* type) {
    log_call("oidnNewFilter %s", type);
    if (strcmp(type, "RT") != 0) {
        set_error(device, kErrorInvalidOperation, "stub: unknown filter type");
        return NULL;
    }
    StubFilter* filter = calloc(1, sizeof(StubFilter));
    filter->device = device;
    filter->input_scale = NAN;
    ++g_live_objects;
    return filter;
}

void oidnReleaseFilter(void* handle) {
    log_call("oidnReleaseFilter");
    if (handle) {
        free(handle);
        --g_live_objects;
    }
}

void oidnSetSharedFilterImage(void* handle, const char* name, void* ptr, int format, size_t width, size_t height,
                              size_t byte_offset, size_t pixel_byte_stride, size_t row_byte_stride) {
    StubFilter* filter = handle;
    log_call("oidnSetSharedFilterImage %s format=%d size=%zux%zu offset=%zu pixelStride=%zu rowStride=%zu", name,
             format, width, height, byte_offset, pixel_byte_stride, row_byte_stride);
    StubImage* image = NULL;
    if (strcmp(name, "color") == 0) image = &filter->color;
    if (strcmp(name, "albedo") == 0) image = &filter->albedo;
    if (strcmp(name, "normal") == 0) image = &filter->normal;
    if (strcmp(name, "output") == 0) image = &filter->output;
    if (!image) return; /* OIDN only warns about unknown names */
    image->set = true;
    image->ptr = ptr;
    image->format = format;
    image->width = width;
    image->height = height;
    image->offset = byte_offset;
    image->pixel_stride = pixel_byte_stride;
    image->row_stride = row_byte_stride;
    filter->committed = false;
}

void oidnSetFilterBool(void* handle, const char* name, bool value) {
    StubFilter* filter = handle;
    log_call("oidnSetFilterBool %s=%d", name, value ? 1 : 0);
    if (strcmp(name, "hdr") == 0) filter->hdr = value;
    if (strcmp(name, "srgb") == 0) filter->srgb = value;
    if (strcmp(name, "cleanAux") == 0) filter->clean_aux = value;
    filter->committed = false;
}

void oidnSetFilterInt(void* handle, const char* name, int value) {
    StubFilter* filter = handle;
    log_call("oidnSetFilterInt %s=%d", name, value);
    if (strcmp(name, "quality") == 0) filter->quality = value;
    filter->committed = false;
}

void oidnSetFilterFloat(void* handle, const char* name, float value) {
    StubFilter* filter = handle;
    if (isnan(value)) {
        log_call("oidnSetFilterFloat %s=nan", name);
    } else {
        log_call("oidnSetFilterFloat %s=%g", name, (double)value);
    }
    if (strcmp(name, "inputScale") == 0) filter->input_scale = value;
    filter->committed = false;
}

void oidnSetFilterProgressMonitorFunction(void* handle, ProgressMonitor monitor, void* user) {
    StubFilter* filter = handle;
    log_call("oidnSetFilterProgressMonitorFunction %s", monitor ? "set" : "cleared");
    filter->monitor = monitor;
    filter->monitor_user = user;
}

static size_t format_size(int format) {
    return format == kFormatFloat3 ? 12 : format == kFormatHalf3 ? 6 : 0;
}

/* Checks one image; returns false after storing an error. */
static bool check_image(StubFilter* filter, const StubImage* image, const char* name, const StubImage* color) {
    char message[256];
    if (!image->set) return true;
    const size_t pixel = format_size(image->format);
    if (pixel == 0) {
        snprintf(message, sizeof(message), "stub: %s has unsupported format %d", name, image->format);
    } else if (image->ptr == NULL) {
        snprintf(message, sizeof(message), "stub: %s has no data", name);
    } else if (image->width != color->width || image->height != color->height) {
        snprintf(message, sizeof(message), "stub: %s is %zux%zu but color is %zux%zu", name, image->width,
                 image->height, color->width, color->height);
    } else if (image->pixel_stride < pixel) {
        snprintf(message, sizeof(message), "stub: %s pixel stride %zu < %zu", name, image->pixel_stride, pixel);
    } else if (image->row_stride < image->pixel_stride * image->width) {
        snprintf(message, sizeof(message), "stub: %s row stride %zu < %zu", name, image->row_stride,
                 image->pixel_stride * image->width);
    } else {
        return true;
    }
    set_error(filter->device, kErrorInvalidOperation, message);
    return false;
}

void oidnCommitFilter(void* handle) {
    StubFilter* filter = handle;
    log_call("oidnCommitFilter");
    if (env_flag("STUB_FAIL_COMMIT")) {
        set_error(filter->device, kErrorInvalidOperation, "stub: commit failed on request (STUB_FAIL_COMMIT)");
        return;
    }
    if (!filter->color.set || !filter->output.set) {
        set_error(filter->device, kErrorInvalidOperation, "stub: color and output images are required");
        return;
    }
    if (filter->normal.set && !filter->albedo.set) {
        set_error(filter->device, kErrorInvalidOperation, "stub: normal requires albedo");
        return;
    }
    if (filter->hdr && filter->srgb) {
        set_error(filter->device, kErrorInvalidOperation, "stub: hdr and srgb are exclusive");
        return;
    }
    if (filter->quality != 0 && (filter->quality < 4 || filter->quality > 6)) {
        set_error(filter->device, kErrorInvalidOperation, "stub: invalid quality");
        return;
    }
    if (!check_image(filter, &filter->color, "color", &filter->color) ||
        !check_image(filter, &filter->albedo, "albedo", &filter->color) ||
        !check_image(filter, &filter->normal, "normal", &filter->color) ||
        !check_image(filter, &filter->output, "output", &filter->color)) {
        return;
    }
    filter->committed = true;
}

static float half_to_float(uint16_t h) {
    const int exponent = (h >> 10) & 0x1f;
    const int mantissa = h & 0x3ff;
    float v;
    if (exponent == 0) {
        v = ldexpf((float)mantissa, -24);
    } else if (exponent == 31) {
        v = mantissa ? NAN : INFINITY;
    } else {
        v = ldexpf((float)(mantissa | 0x400), exponent - 25);
    }
    return (h & 0x8000) ? -v : v;
}

static uint16_t float_to_half(float f) {
    uint16_t sign = signbit(f) ? 0x8000 : 0;
    f = fabsf(f);
    if (isnan(f)) return 0x7e00;
    if (f >= 65520.0f) return sign | 0x7c00;
    if (f < ldexpf(1.0f, -14)) return sign | (uint16_t)lrintf(f * ldexpf(1.0f, 24));
    int exponent;
    const float m = frexpf(f, &exponent);  /* f = m * 2^exponent, m in [0.5, 1) */
    long mantissa = lrintf(ldexpf(m, 11)); /* 1024..2048 */
    if (mantissa == 2048) {
        mantissa = 1024;
        ++exponent;
    }
    return sign | (uint16_t)(((exponent + 14) << 10) | (mantissa & 0x3ff));
}

static unsigned char* pixel_at(const StubImage* image, size_t x, size_t y) {
    return image->ptr + image->offset + y * image->row_stride + x * image->pixel_stride;
}

static float read_channel(const StubImage* image, size_t x, size_t y, size_t c) {
    const unsigned char* p = pixel_at(image, x, y);
    if (image->format == kFormatHalf3) {
        uint16_t h;
        memcpy(&h, p + 2 * c, 2);
        return half_to_float(h);
    }
    float f;
    memcpy(&f, p + 4 * c, 4);
    return f;
}

static void write_channel(const StubImage* image, size_t x, size_t y, size_t c, float v) {
    unsigned char* p = pixel_at(image, x, y);
    if (image->format == kFormatHalf3) {
        const uint16_t h = float_to_half(v);
        memcpy(p + 2 * c, &h, 2);
        return;
    }
    memcpy(p + 4 * c, &v, 4);
}

static bool report(StubFilter* filter, double n) {
    return filter->monitor == NULL || filter->monitor(filter->monitor_user, n);
}

void oidnExecuteFilter(void* handle) {
    StubFilter* filter = handle;
    log_call("oidnExecuteFilter");
    if (!filter->committed) {
        set_error(filter->device, kErrorInvalidOperation, "stub: filter is not committed");
        return;
    }
    if (env_flag("STUB_FAIL_EXECUTE")) {
        set_error(filter->device, kErrorOutOfMemory, "stub: out of memory on request (STUB_FAIL_EXECUTE)");
        return;
    }
    if (!report(filter, 0.0) || !report(filter, 0.5)) {
        set_error(filter->device, kErrorCancelled, "stub: execution was cancelled");
        return;
    }
    for (size_t y = 0; y < filter->color.height; ++y) {
        for (size_t x = 0; x < filter->color.width; ++x) {
            float rgb[3];
            for (size_t c = 0; c < 3; ++c) rgb[c] = read_channel(&filter->color, x, y, c);
            for (size_t c = 0; c < 3; ++c) write_channel(&filter->output, x, y, c, 0.5f * rgb[c]);
        }
    }
    report(filter, 1.0);
}
