// Error values: codes for out-of-memory and wrong-state calls, and exceptions mapped at a boundary.
#include <himalaya/base/result.h>

#include <gtest/gtest.h>

#include <new>
#include <stdexcept>

using himalaya::ErrorCode;

TEST(Result, ExceptionsMapToCodes) {
    const std::bad_alloc oom;
    EXPECT_EQ(himalaya::exception_error("load", &oom).code, ErrorCode::kOutOfMemory);
    const std::length_error too_long("vector");
    EXPECT_EQ(himalaya::exception_error("load", &too_long).code, ErrorCode::kOutOfMemory);
    const std::runtime_error other("boom");
    const himalaya::Error e = himalaya::exception_error("load", &other);
    EXPECT_EQ(e.code, ErrorCode::kInternal);
    EXPECT_EQ(e.message, "load: boom");
    EXPECT_EQ(himalaya::exception_error("x", nullptr).code, ErrorCode::kInternal);
}

TEST(Result, EveryCodeHasAName) {
    for (ErrorCode c :
         {ErrorCode::kInvalidArgument, ErrorCode::kNotFound, ErrorCode::kIoError, ErrorCode::kFormatError,
          ErrorCode::kUnsupported, ErrorCode::kVulkanError, ErrorCode::kCancelled, ErrorCode::kOutOfMemory,
          ErrorCode::kInvalidOperation, ErrorCode::kThresholdExceeded, ErrorCode::kDeviceLost, ErrorCode::kInternal}) {
        EXPECT_STRNE(himalaya::error_code_name(c), "unknown error");
    }
    EXPECT_STREQ(himalaya::error_code_name(ErrorCode::kInvalidOperation), "invalid operation");
}
