#include <himalaya/rhi/pipeline.h>

#include <utility>

namespace himalaya::rhi {

namespace {

struct ModuleGuard {
    VkDevice device = VK_NULL_HANDLE;
    VkShaderModule module = VK_NULL_HANDLE;
    ~ModuleGuard() {
        if (module) vkDestroyShaderModule(device, module, nullptr);
    }
};

Status make_module(VkDevice device, std::span<const uint32_t> spirv, ModuleGuard& out, const char* what) {
    if (spirv.empty()) return make_error(ErrorCode::kNotFound, std::string("no SPIR-V for ") + what + " shader");
    VkShaderModuleCreateInfo info{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
    info.codeSize = spirv.size_bytes();
    info.pCode = spirv.data();
    out.device = device;
    HIMALAYA_VK(vkCreateShaderModule(device, &info, nullptr, &out.module));
    return {};
}

struct Specialization {
    std::vector<VkSpecializationMapEntry> entries;
    std::vector<uint32_t> data;
    VkSpecializationInfo info{};
    const VkSpecializationInfo* build(const std::vector<SpecConstant>& constants) {
        if (constants.empty()) return nullptr;
        for (size_t i = 0; i < constants.size(); ++i) {
            entries.push_back({constants[i].id, uint32_t(i * 4), 4});
            data.push_back(constants[i].value);
        }
        info.mapEntryCount = uint32_t(entries.size());
        info.pMapEntries = entries.data();
        info.dataSize = data.size() * 4;
        info.pData = data.data();
        return &info;
    }
};

Status make_layout(VkDevice device, const std::vector<VkDescriptorSetLayout>& sets,
                   const std::vector<VkPushConstantRange>& push, VkPipelineLayout* out) {
    VkPipelineLayoutCreateInfo info{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
    info.setLayoutCount = uint32_t(sets.size());
    info.pSetLayouts = sets.data();
    info.pushConstantRangeCount = uint32_t(push.size());
    info.pPushConstantRanges = push.data();
    HIMALAYA_VK(vkCreatePipelineLayout(device, &info, nullptr, out));
    return {};
}

}  // namespace

Result<Pipeline> Pipeline::create_graphics(Context& ctx, const GraphicsPipelineDesc& desc) {
    ModuleGuard vs, fs;
    HIMALAYA_TRY(make_module(ctx.device(), desc.vertex.spirv, vs, "vertex"));
    HIMALAYA_TRY(make_module(ctx.device(), desc.fragment.spirv, fs, "fragment"));
    Pipeline p;
    p.ctx_ = &ctx;
    p.bind_point_ = VK_PIPELINE_BIND_POINT_GRAPHICS;
    HIMALAYA_TRY(make_layout(ctx.device(), desc.set_layouts, desc.push_constants, &p.layout_));

    Specialization vs_spec, fs_spec;
    VkPipelineShaderStageCreateInfo stages[2]{};
    stages[0] = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO,
                 nullptr,
                 0,
                 VK_SHADER_STAGE_VERTEX_BIT,
                 vs.module,
                 "main",
                 vs_spec.build(desc.vertex.constants)};
    stages[1] = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO,
                 nullptr,
                 0,
                 VK_SHADER_STAGE_FRAGMENT_BIT,
                 fs.module,
                 "main",
                 fs_spec.build(desc.fragment.constants)};

    VkPipelineVertexInputStateCreateInfo vertex_input{VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO};
    vertex_input.vertexBindingDescriptionCount = uint32_t(desc.vertex_bindings.size());
    vertex_input.pVertexBindingDescriptions = desc.vertex_bindings.data();
    vertex_input.vertexAttributeDescriptionCount = uint32_t(desc.vertex_attributes.size());
    vertex_input.pVertexAttributeDescriptions = desc.vertex_attributes.data();
    VkPipelineInputAssemblyStateCreateInfo assembly{VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO};
    assembly.topology = VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST;
    VkPipelineViewportStateCreateInfo viewport{VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO};
    viewport.viewportCount = 1;
    viewport.scissorCount = 1;
    VkPipelineRasterizationStateCreateInfo raster{VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO};
    raster.polygonMode = VK_POLYGON_MODE_FILL;
    raster.cullMode = desc.cull_mode;
    raster.frontFace = desc.front_face;
    raster.lineWidth = 1.0f;
    VkPipelineMultisampleStateCreateInfo multisample{VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO};
    multisample.rasterizationSamples = VK_SAMPLE_COUNT_1_BIT;
    VkPipelineDepthStencilStateCreateInfo depth{VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO};
    depth.depthTestEnable = desc.depth_test;
    depth.depthWriteEnable = desc.depth_write;
    depth.depthCompareOp = desc.depth_compare;
    std::vector<VkPipelineColorBlendAttachmentState> blend(desc.color_formats.size());
    for (auto& b : blend) {
        b.colorWriteMask =
            VK_COLOR_COMPONENT_R_BIT | VK_COLOR_COMPONENT_G_BIT | VK_COLOR_COMPONENT_B_BIT | VK_COLOR_COMPONENT_A_BIT;
    }
    VkPipelineColorBlendStateCreateInfo blend_state{VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO};
    blend_state.attachmentCount = uint32_t(blend.size());
    blend_state.pAttachments = blend.data();
    const VkDynamicState dynamic[] = {VK_DYNAMIC_STATE_VIEWPORT, VK_DYNAMIC_STATE_SCISSOR};
    VkPipelineDynamicStateCreateInfo dynamic_state{VK_STRUCTURE_TYPE_PIPELINE_DYNAMIC_STATE_CREATE_INFO};
    dynamic_state.dynamicStateCount = 2;
    dynamic_state.pDynamicStates = dynamic;
    VkPipelineRenderingCreateInfo rendering{VK_STRUCTURE_TYPE_PIPELINE_RENDERING_CREATE_INFO};
    rendering.colorAttachmentCount = uint32_t(desc.color_formats.size());
    rendering.pColorAttachmentFormats = desc.color_formats.data();
    rendering.depthAttachmentFormat = desc.depth_format;

    VkGraphicsPipelineCreateInfo info{VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO, &rendering};
    info.stageCount = 2;
    info.pStages = stages;
    info.pVertexInputState = &vertex_input;
    info.pInputAssemblyState = &assembly;
    info.pViewportState = &viewport;
    info.pRasterizationState = &raster;
    info.pMultisampleState = &multisample;
    info.pDepthStencilState = &depth;
    info.pColorBlendState = &blend_state;
    info.pDynamicState = &dynamic_state;
    info.layout = p.layout_;
    HIMALAYA_VK(vkCreateGraphicsPipelines(ctx.device(), ctx.pipeline_cache(), 1, &info, nullptr, &p.pipeline_));
    if (desc.name) ctx.set_name(VK_OBJECT_TYPE_PIPELINE, uint64_t(p.pipeline_), desc.name);
    return p;
}

Result<Pipeline> Pipeline::create_compute(Context& ctx, const ComputePipelineDesc& desc) {
    ModuleGuard cs;
    HIMALAYA_TRY(make_module(ctx.device(), desc.shader.spirv, cs, "compute"));
    Pipeline p;
    p.ctx_ = &ctx;
    p.bind_point_ = VK_PIPELINE_BIND_POINT_COMPUTE;
    HIMALAYA_TRY(make_layout(ctx.device(), desc.set_layouts, desc.push_constants, &p.layout_));
    Specialization spec;
    VkComputePipelineCreateInfo info{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
    info.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO,
                  nullptr,
                  0,
                  VK_SHADER_STAGE_COMPUTE_BIT,
                  cs.module,
                  "main",
                  spec.build(desc.shader.constants)};
    info.layout = p.layout_;
    HIMALAYA_VK(vkCreateComputePipelines(ctx.device(), ctx.pipeline_cache(), 1, &info, nullptr, &p.pipeline_));
    if (desc.name) ctx.set_name(VK_OBJECT_TYPE_PIPELINE, uint64_t(p.pipeline_), desc.name);
    return p;
}

Pipeline& Pipeline::operator=(Pipeline&& o) noexcept {
    if (this != &o) {
        reset();
        ctx_ = std::exchange(o.ctx_, nullptr);
        pipeline_ = std::exchange(o.pipeline_, VK_NULL_HANDLE);
        layout_ = std::exchange(o.layout_, VK_NULL_HANDLE);
        bind_point_ = o.bind_point_;
    }
    return *this;
}

void Pipeline::reset() {
    if (ctx_ && (pipeline_ || layout_)) {
        VkDevice device = ctx_->device();
        VkPipeline pipeline = pipeline_;
        VkPipelineLayout layout = layout_;
        ctx_->defer_destroy([device, pipeline, layout] {
            if (pipeline) vkDestroyPipeline(device, pipeline, nullptr);
            if (layout) vkDestroyPipelineLayout(device, layout, nullptr);
        });
    }
    pipeline_ = VK_NULL_HANDLE;
    layout_ = VK_NULL_HANDLE;
}

}  // namespace himalaya::rhi
