#include <himalaya/denoise/unet/unet_engine.h>

#include <oneapi/dnnl/dnnl.hpp>

#include <dlfcn.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <new>
#include <optional>
#include <string_view>
#include <thread>
#include <unordered_map>

namespace himalaya::denoise {
namespace {

using dnnl::memory;
using Tag = memory::format_tag;
constexpr auto kF32 = memory::data_type::f32;
constexpr uint64_t kArenaAlignment = 64;

// An activation (or scratchpad) in the arena: its layout, size and the steps that use it.
// A buffer with a parent is a part of it (a concat's inputs written in place): it is not placed on
// its own, its offset is the parent's plus parent_offset, and its lifetime is folded into the parent's.
struct Buffer {
    memory::desc desc;
    uint64_t size = 0;
    int first = 0;
    int last = 0;
    uint64_t offset = 0;
    int parent = -1;
    uint64_t parent_offset = 0;
};

// One primitive execution: how to create the primitive, and which buffers feed which arguments.
struct Step {
    std::function<dnnl::primitive()> make;
    std::vector<std::pair<int, int>> args;  // (DNNL_ARG_*, buffer)
    int conv = -1;                          // conv steps: weights and bias are bound separately
    memory::desc weights_desc;
    double flops = 0.0;
    std::string label;  // the conv's tensor prefix, or "pool", "upsample", "concat", "reorder"
};

struct Plan {
    std::vector<Buffer> buffers;
    std::vector<Step> steps;
    int input = -1;
    int output = -1;
    uint64_t arena_size = 0;
};

uint64_t align_up(uint64_t v) {
    return (v + kArenaAlignment - 1) / kArenaAlignment * kArenaAlignment;
}

// Greedy offset assignment (largest first, lowest gap that is free over the buffer's lifetime).
uint64_t place_buffers(std::vector<Buffer>& buffers) {
    for (const Buffer& b : buffers) {
        if (b.parent < 0) continue;
        Buffer& parent = buffers[size_t(b.parent)];
        parent.first = std::min(parent.first, b.first);
        parent.last = std::max(parent.last, b.last);
    }
    std::vector<size_t> order;
    for (size_t i = 0; i < buffers.size(); ++i) {
        if (buffers[i].parent < 0) order.push_back(i);
    }
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return buffers[a].size > buffers[b].size; });
    std::vector<size_t> placed;
    uint64_t total = 0;
    for (size_t i : order) {
        Buffer& b = buffers[i];
        std::vector<const Buffer*> live;
        for (size_t p : placed) {
            const Buffer& o = buffers[p];
            if (o.first <= b.last && b.first <= o.last) live.push_back(&o);
        }
        std::sort(live.begin(), live.end(), [](const Buffer* x, const Buffer* y) { return x->offset < y->offset; });
        uint64_t offset = 0;
        for (const Buffer* o : live) {
            if (offset + b.size <= o->offset) break;
            offset = std::max(offset, o->offset + o->size);
        }
        b.offset = offset;
        total = std::max(total, offset + b.size);
        placed.push_back(i);
    }
    for (Buffer& b : buffers) {
        if (b.parent >= 0) b.offset = buffers[size_t(b.parent)].offset + b.parent_offset;
    }
    return total;
}

// UnetLayout::kBlocked, or kAuto under HIMALAYA_UNET_LAYOUT=blocked (read once): convs take
// nChw16c (or nChw8c) activations even where oneDNN's own choice is another layout.
bool blocked_layout(UnetLayout layout) {
    static const bool env_blocked = [] {
        const char* v = std::getenv("HIMALAYA_UNET_LAYOUT");
        return v && std::string_view(v) == "blocked";
    }();
    return layout == UnetLayout::kBlocked || env_blocked;
}

// The channel-blocked layout (nChw8c or nChw16c) that `desc` has, or none.
std::optional<Tag> channel_blocked_tag(const memory::desc& desc) {
    const memory::dims dims = desc.dims();
    if (dims.size() != 4) return std::nullopt;
    for (const Tag tag : {Tag::nChw8c, Tag::nChw16c}) {
        if (desc == memory::desc(dims, kF32, tag)) return tag;
    }
    return std::nullopt;
}

dnnl::primitive_attr make_attr(bool relu) {
    dnnl::primitive_attr attr;
    attr.set_scratchpad_mode(dnnl::scratchpad_mode::user);
    if (relu) {
        dnnl::post_ops ops;
        ops.append_eltwise(1.0f, dnnl::algorithm::eltwise_relu, 0.0f, 0.0f);
        attr.set_post_ops(ops);
    }
    return attr;
}

// Plans buffers and steps (primitive descriptors only, no JIT, no allocation).
Plan make_plan(const UnetNetwork& net, const dnnl::engine& eng, uint32_t width, uint32_t height, UnetLayout layout) {
    Plan plan;
    const bool blocked = blocked_layout(layout);
    auto add_buffer = [&](const memory::desc& desc, int first) {
        plan.buffers.push_back({desc, align_up(desc.get_size()), first, first, 0});
        return int(plan.buffers.size() - 1);
    };
    auto use = [&](int buffer) {
        plan.buffers[size_t(buffer)].last = std::max(plan.buffers[size_t(buffer)].last, int(plan.steps.size()));
    };
    // Appends a step; its scratchpad becomes a buffer that lives during this step only.
    auto add_step = [&](Step step, const memory::desc& scratchpad) {
        const int index = int(plan.steps.size());
        if (scratchpad.get_size() > 0) step.args.emplace_back(DNNL_ARG_SCRATCHPAD, add_buffer(scratchpad, index));
        plan.steps.push_back(std::move(step));
    };
    auto dims_of = [&](uint32_t channels, uint32_t scale) {
        return memory::dims{1, memory::dim(channels), memory::dim(height / scale), memory::dim(width / scale)};
    };
    auto reorder_to = [&](int src, const memory::desc& desc) {
        const auto pd = dnnl::reorder::primitive_desc(eng, plan.buffers[size_t(src)].desc, eng, desc, make_attr(false));
        use(src);
        const int dst = add_buffer(desc, int(plan.steps.size()));
        Step step;
        step.make = [pd] { return dnnl::reorder(pd); };
        step.args = {{DNNL_ARG_SRC, src}, {DNNL_ARG_DST, dst}};
        step.label = "reorder";
        add_step(std::move(step), pd.scratchpad_desc());
        return dst;
    };

    const std::vector<UnetTensorShape>& shapes = net.shapes();
    // The primitive descriptor of conv op i (its layouts chosen by oneDNN from the shapes alone).
    auto conv_pd = [&](size_t i) {
        const UnetOp& op = net.ops()[i];
        const UnetConv& c = net.convs()[size_t(op.conv)];
        const memory::dims src_dims = dims_of(shapes[size_t(op.src0)].channels, shapes[size_t(op.src0)].scale);
        const memory::dims dst_dims = dims_of(shapes[i + 1].channels, shapes[i + 1].scale);
        const memory::desc weights_any({memory::dim(c.out_channels), memory::dim(c.in_channels), 3, 3}, kF32, Tag::any);
        const memory::desc bias({memory::dim(c.out_channels)}, kF32, Tag::x);
        auto make = [&](Tag tag) {
            const dnnl::convolution_forward::desc desc(dnnl::prop_kind::forward_inference,
                                                       dnnl::algorithm::convolution_direct,
                                                       memory::desc(src_dims, kF32, tag), weights_any, bias,
                                                       memory::desc(dst_dims, kF32, tag), {1, 1}, {1, 1}, {1, 1});
            return dnnl::convolution_forward::primitive_desc(desc, make_attr(true), eng);
        };
        dnnl::convolution_forward::primitive_desc pd = make(Tag::any);
        if (blocked && !channel_blocked_tag(pd.src_desc())) {
            for (const Tag tag : {Tag::nChw16c, Tag::nChw8c}) {
                try {
                    dnnl::convolution_forward::primitive_desc forced = make(tag);
                    if (std::string_view(forced.impl_info_str()).substr(0, 3) != "ref") return forced;
                } catch (const dnnl::error&) {  // this ISA has no kernel for the layout: try the next
                }
            }
        }
        return pd;
    };
    // A concat costs nothing when its inputs already lie side by side: in a channel-blocked layout
    // (N = 1) the concatenation of [up, skip] is up's blocks followed by skip's, so if the conv that
    // reads it wants that layout and up's channels fill whole blocks, the two buffers become the two
    // parts of one (the planner keeps them adjacent) and no step runs. Returns the joined buffer, or
    // -1 when the layouts do not allow it (then oneDNN's concat runs).
    auto concat_in_place = [&](size_t i, int up, int skip) {
        if (i + 1 >= net.ops().size()) return -1;
        const UnetOp& next = net.ops()[i + 1];
        if (next.kind != UnetOp::Kind::kConv || next.src0 != int(i + 1)) return -1;
        const memory::desc want = conv_pd(i + 1).src_desc();
        const std::optional<Tag> tag = channel_blocked_tag(want);
        if (!tag || channel_blocked_tag(plan.buffers[size_t(up)].desc) != tag) return -1;
        const uint64_t block = *tag == Tag::nChw8c ? 8 : 16;
        if (plan.buffers[size_t(up)].desc.dims()[1] % memory::dim(block) != 0) return -1;
        // A skip in another layout (the network input where the first conv reads it planar) is
        // reordered into the blocked one: one pass over its few channels instead of a generic concat.
        const memory::desc skip_desc(plan.buffers[size_t(skip)].desc.dims(), kF32, *tag);
        if (plan.buffers[size_t(up)].desc.get_size() + skip_desc.get_size() != want.get_size()) return -1;
        if (plan.buffers[size_t(up)].parent >= 0 || plan.buffers[size_t(skip)].parent >= 0) return -1;
        if (plan.buffers[size_t(skip)].desc != skip_desc) skip = reorder_to(skip, skip_desc);
        const int joined = add_buffer(want, int(plan.steps.size()));
        plan.buffers[size_t(up)].parent = joined;
        plan.buffers[size_t(skip)].parent = joined;
        plan.buffers[size_t(skip)].parent_offset = plan.buffers[size_t(up)].desc.get_size();
        return joined;
    };
    std::vector<int> tensor_buffer(shapes.size(), -1);
    plan.input = add_buffer(memory::desc(dims_of(shapes[0].channels, 1), kF32, Tag::nchw), 0);
    tensor_buffer[0] = plan.input;
    for (size_t i = 0; i < net.ops().size(); ++i) {
        const UnetOp& op = net.ops()[i];
        const UnetTensorShape in = shapes[size_t(op.src0)];
        const UnetTensorShape out = shapes[i + 1];
        const memory::desc dst_any(dims_of(out.channels, out.scale), kF32, Tag::any);
        int src = tensor_buffer[size_t(op.src0)];
        Step step;
        memory::desc scratchpad;
        if (op.kind == UnetOp::Kind::kConv) {
            const UnetConv& c = net.convs()[size_t(op.conv)];
            const dnnl::convolution_forward::primitive_desc pd = conv_pd(i);
            if (pd.src_desc() != plan.buffers[size_t(src)].desc) {
                src = reorder_to(src, pd.src_desc());
                tensor_buffer[size_t(op.src0)] = src;  // later readers (a concat's skip) take it as it is
            }
            step.make = [pd] { return dnnl::convolution_forward(pd); };
            step.conv = op.conv;
            step.label = c.name;
            step.weights_desc = pd.weights_desc();
            const uint32_t layer_height = height / in.scale, layer_width = width / in.scale;  // as dims_of()
            step.flops = 2.0 * c.out_channels * c.in_channels * 9.0 * layer_height * layer_width;
            use(src);
            step.args = {{DNNL_ARG_SRC, src}, {DNNL_ARG_DST, add_buffer(pd.dst_desc(), int(plan.steps.size()))}};
            scratchpad = pd.scratchpad_desc();
        } else if (op.kind == UnetOp::Kind::kPool) {
            const dnnl::pooling_forward::desc desc(dnnl::prop_kind::forward_inference, dnnl::algorithm::pooling_max,
                                                   plan.buffers[size_t(src)].desc, dst_any, {2, 2}, {2, 2}, {0, 0},
                                                   {0, 0});
            const dnnl::pooling_forward::primitive_desc pd(desc, make_attr(false), eng);
            step.make = [pd] { return dnnl::pooling_forward(pd); };
            step.label = "pool";
            use(src);
            step.args = {{DNNL_ARG_SRC, src}, {DNNL_ARG_DST, add_buffer(pd.dst_desc(), int(plan.steps.size()))}};
            scratchpad = pd.scratchpad_desc();
        } else if (op.kind == UnetOp::Kind::kUpsample) {
            const dnnl::resampling_forward::desc desc(dnnl::prop_kind::forward_inference,
                                                      dnnl::algorithm::resampling_nearest,
                                                      plan.buffers[size_t(src)].desc, dst_any);
            const dnnl::resampling_forward::primitive_desc pd(desc, make_attr(false), eng);
            step.make = [pd] { return dnnl::resampling_forward(pd); };
            step.label = "upsample";
            use(src);
            step.args = {{DNNL_ARG_SRC, src}, {DNNL_ARG_DST, add_buffer(pd.dst_desc(), int(plan.steps.size()))}};
            scratchpad = pd.scratchpad_desc();
        } else {
            const int skip = tensor_buffer[size_t(op.src1)];
            if (const int joined = concat_in_place(i, src, skip); joined >= 0) {
                tensor_buffer[i + 1] = joined;
                continue;
            }
            const dnnl::concat::primitive_desc pd(1, {plan.buffers[size_t(src)].desc, plan.buffers[size_t(skip)].desc},
                                                  eng, make_attr(false));
            step.make = [pd] { return dnnl::concat(pd); };
            step.label = "concat";
            use(src);
            use(skip);
            step.args = {{DNNL_ARG_MULTIPLE_SRC, src},
                         {DNNL_ARG_MULTIPLE_SRC + 1, skip},
                         {DNNL_ARG_DST, add_buffer(pd.dst_desc(), int(plan.steps.size()))}};
            scratchpad = pd.scratchpad_desc();
        }
        const int dst = step.args.back().second;
        add_step(std::move(step), scratchpad);
        tensor_buffer[i + 1] = dst;
    }
    const memory::desc output_desc(dims_of(3, 1), kF32, Tag::nchw);
    plan.output = tensor_buffer.back();
    if (plan.buffers[size_t(plan.output)].desc != output_desc) plan.output = reorder_to(plan.output, output_desc);
    plan.buffers[size_t(plan.output)].last = INT_MAX;  // read by the caller after run()
    plan.arena_size = place_buffers(plan.buffers);
    return plan;
}

Error dnnl_failure(const dnnl::error& e, uint32_t width, uint32_t height) {
    return make_error(ErrorCode::kInternal, "unet: oneDNN failed for a " + std::to_string(width) + "x" +
                                                std::to_string(height) + " tile: " + e.what());
}

Error out_of_memory(uint64_t bytes, uint32_t width, uint32_t height) {
    return make_error(ErrorCode::kInternal, "unet: out of memory allocating " + std::to_string(bytes >> 20) +
                                                " MiB for a " + std::to_string(width) + "x" + std::to_string(height) +
                                                " tile; set a lower max_memory_mb");
}

struct FreeDeleter {
    void operator()(uint8_t* p) const { std::free(p); }
};

}  // namespace

void set_unet_threads(uint32_t threads) {
    // oneDNN is built on OpenMP here; libgomp is loaded with it, so look its setter up at runtime
    // instead of linking the OpenMP runtime ourselves.
    using SetThreads = void (*)(int);
    static const auto set = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "omp_set_num_threads"));
    if (!set) return;
    set(int(unet_thread_count(threads)));
}

uint32_t unet_thread_count(uint32_t threads) {
    return threads ? threads : std::max(1u, std::thread::hardware_concurrency());
}

struct UnetEngine::Impl {
    std::shared_ptr<const UnetNetwork> network;
    uint32_t width = 0;
    uint32_t height = 0;
    dnnl::engine engine;
    dnnl::stream stream;
    Plan plan;
    std::unique_ptr<uint8_t, FreeDeleter> arena;
    std::vector<dnnl::primitive> primitives;
    std::vector<std::unordered_map<int, memory>> args;
    std::vector<memory> weights;  // per conv
    std::vector<memory> biases;
    double total_flops = 0.0;
    std::vector<UnetStepTiming> timings;  // of the last run()

    [[nodiscard]] float* buffer_data(int buffer) const {
        return reinterpret_cast<float*>(arena.get() + plan.buffers[size_t(buffer)].offset);
    }
};

UnetEngine::UnetEngine(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
UnetEngine::~UnetEngine() = default;

Result<uint64_t> UnetEngine::estimate_bytes(const UnetNetwork& network, uint32_t width, uint32_t height,
                                            UnetLayout layout) {
    if (width == 0 || height == 0 || width % 16 || height % 16) {
        return make_error(ErrorCode::kInvalidArgument, "unet: tile size must be a positive multiple of 16");
    }
    try {
        const dnnl::engine eng(dnnl::engine::kind::cpu, 0);
        return make_plan(network, eng, width, height, layout).arena_size;
    } catch (const dnnl::error& e) {
        return dnnl_failure(e, width, height);
    }
}

Result<std::unique_ptr<UnetEngine>> UnetEngine::create(std::shared_ptr<const UnetNetwork> network, uint32_t width,
                                                       uint32_t height, UnetLayout layout) {
    if (!network || width == 0 || height == 0 || width % 16 || height % 16) {
        return make_error(ErrorCode::kInvalidArgument, "unet: tile size must be a positive multiple of 16");
    }
    auto impl = std::make_unique<Impl>();
    impl->network = std::move(network);
    impl->width = width;
    impl->height = height;
    try {
        impl->engine = dnnl::engine(dnnl::engine::kind::cpu, 0);
        impl->stream = dnnl::stream(impl->engine);
        impl->plan = make_plan(*impl->network, impl->engine, width, height, layout);
        Plan& plan = impl->plan;
        impl->arena.reset(static_cast<uint8_t*>(
            std::aligned_alloc(kArenaAlignment, std::max<uint64_t>(plan.arena_size, kArenaAlignment))));
        if (!impl->arena) return out_of_memory(plan.arena_size, width, height);
        std::vector<memory> mems;
        for (size_t b = 0; b < plan.buffers.size(); ++b) {
            mems.emplace_back(plan.buffers[b].desc, impl->engine, impl->buffer_data(int(b)));
        }
        const std::vector<UnetConv>& convs = impl->network->convs();
        impl->weights.resize(convs.size());
        impl->biases.resize(convs.size());
        for (const Step& step : plan.steps) {
            impl->primitives.push_back(step.make());
            std::unordered_map<int, memory> args;
            for (const auto& [arg, buffer] : step.args) args.emplace(arg, mems[size_t(buffer)]);
            if (step.conv >= 0) {
                const UnetConv& c = convs[size_t(step.conv)];
                const memory::desc user_desc({memory::dim(c.out_channels), memory::dim(c.in_channels), 3, 3}, kF32,
                                             Tag::oihw);
                memory user(user_desc, impl->engine, const_cast<float*>(c.weights.data()));
                memory packed(step.weights_desc, impl->engine);
                dnnl::reorder(user, packed).execute(impl->stream, user, packed);
                memory bias(memory::desc({memory::dim(c.out_channels)}, kF32, Tag::x), impl->engine);
                std::memcpy(bias.get_data_handle(), c.bias.data(), c.bias.size() * sizeof(float));
                args.emplace(DNNL_ARG_WEIGHTS, packed);
                args.emplace(DNNL_ARG_BIAS, bias);
                impl->weights[size_t(step.conv)] = packed;
                impl->biases[size_t(step.conv)] = bias;
            }
            impl->args.push_back(std::move(args));
            impl->total_flops += step.flops;
            impl->timings.push_back({step.label, 0.0, step.flops});
        }
        impl->stream.wait();
    } catch (const dnnl::error& e) {
        return dnnl_failure(e, width, height);
    } catch (const std::bad_alloc&) {
        return out_of_memory(impl->plan.arena_size, width, height);
    }
    return std::unique_ptr<UnetEngine>(new UnetEngine(std::move(impl)));
}

uint32_t UnetEngine::width() const {
    return impl_->width;
}
uint32_t UnetEngine::height() const {
    return impl_->height;
}
const UnetNetwork& UnetEngine::network() const {
    return *impl_->network;
}
uint64_t UnetEngine::arena_bytes() const {
    return impl_->plan.arena_size;
}
std::span<const UnetStepTiming> UnetEngine::step_timings() const {
    return impl_->timings;
}

std::span<float> UnetEngine::input() {
    return {impl_->buffer_data(impl_->plan.input),
            size_t(impl_->network->input_channels()) * impl_->width * impl_->height};
}

std::span<const float> UnetEngine::output() const {
    return {impl_->buffer_data(impl_->plan.output), size_t(3) * impl_->width * impl_->height};
}

Status UnetEngine::run(const std::function<bool(double)>& step) {
    double done = 0.0;
    for (UnetStepTiming& t : impl_->timings) t.seconds = 0.0;
    try {
        for (size_t i = 0; i < impl_->primitives.size(); ++i) {
            const auto start = std::chrono::steady_clock::now();
            impl_->primitives[i].execute(impl_->stream, impl_->args[i]);
            impl_->stream.wait();
            impl_->timings[i].seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            done += impl_->plan.steps[i].flops;
            if (step && !step(impl_->total_flops > 0 ? done / impl_->total_flops : 1.0)) {
                return make_error(ErrorCode::kCancelled, "unet: denoising cancelled");
            }
        }
    } catch (const dnnl::error& e) {
        return dnnl_failure(e, impl_->width, impl_->height);
    }
    return {};
}

}  // namespace himalaya::denoise
