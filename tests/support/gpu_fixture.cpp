#include "support/gpu_fixture.h"

#include "support/test_env.h"

#include <cstdlib>
#include <string_view>

namespace himalaya::test {

bool test_validation_enabled() {
    ensure_test_environment();
    const char* v = std::getenv("HIMALAYA_TEST_VALIDATION");
    return v == nullptr || std::string_view(v) != "0";
}

std::unique_ptr<rhi::Context> make_test_context(rhi::ContextOptions options) {
    ensure_test_environment();
    options.validation = test_validation_enabled();
    options.validation_from_env = false;
    auto ctx = rhi::Context::create(options);
    if (!ctx) {
        ADD_FAILURE() << "cannot create a Vulkan context: " << ctx.error().message;
        return nullptr;
    }
    return std::move(*ctx);
}

void GpuTest::SetUp() {
    ctx_ = make_test_context();
    if (!ctx_) GTEST_SKIP() << "no Vulkan context";
    ASSERT_EQ(ctx_->validation_enabled(), test_validation_enabled());
}

void GpuTest::TearDown() {
    if (!ctx_) return;
    (void)ctx_->wait_idle();
    const uint32_t before_destroy = ctx_->validation_message_count();
    EXPECT_EQ(before_destroy, 0u) << "validation: " << ctx_->last_validation_message();
    ctx_.reset();
}

}  // namespace himalaya::test
