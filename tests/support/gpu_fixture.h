#pragma once
// GPU test fixture: a Context on lavapipe (VK_DRIVER_FILES set by CTest) with the Khronos
// validation layer and synchronization validation; any validation message fails the test.
#include <himalaya/rhi/context.h>

#include <gtest/gtest.h>

#include <memory>

namespace himalaya::test {

class GpuTest : public ::testing::Test {
protected:
    void SetUp() override;
    void TearDown() override;
    rhi::Context& ctx() { return *ctx_; }

    std::unique_ptr<rhi::Context> ctx_;
};

// A shared context creation for tests that need their own options (validation is set as for
// every test; the rest of `options`, e.g. faults, is kept).
std::unique_ptr<rhi::Context> make_test_context(rhi::ContextOptions options = {});
// Validation is on unless HIMALAYA_TEST_VALIDATION=0 (the ThreadSanitizer run: the validation
// layer's own worker threads are uninstrumented and flood TSan with reports about its internals;
// the regular run keeps validation and synchronization validation on for every GPU test).
bool test_validation_enabled();

}  // namespace himalaya::test
