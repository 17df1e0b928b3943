#include <himalaya/rhi/context.h>
#include <himalaya/rhi/khr_cooperative_matrix.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cstring>
#include <string_view>

namespace himalaya::rhi {

namespace {

bool env_flag(const char* name) {
    const char* v = std::getenv(name);
    return v != nullptr && v[0] != '\0' && std::string_view(v) != "0";
}

bool has_extension(const std::vector<VkExtensionProperties>& list, const char* name) {
    return std::any_of(list.begin(), list.end(),
                       [&](const VkExtensionProperties& e) { return std::strcmp(e.extensionName, name) == 0; });
}

std::vector<VkExtensionProperties> device_extensions(VkPhysicalDevice pd) {
    uint32_t count = 0;
    vkEnumerateDeviceExtensionProperties(pd, nullptr, &count, nullptr);
    std::vector<VkExtensionProperties> list(count);
    vkEnumerateDeviceExtensionProperties(pd, nullptr, &count, list.data());
    return list;
}

std::string lower(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return s;
}

DeviceInfo describe(VkPhysicalDevice pd, uint32_t index) {
    DeviceInfo info;
    info.index = index;
    VkPhysicalDeviceVulkan11Properties props11{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_1_PROPERTIES};
    VkPhysicalDeviceDriverProperties driver{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES, &props11};
    VkPhysicalDeviceProperties2 props{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, &driver};
    vkGetPhysicalDeviceProperties2(pd, &props);
    info.name = props.properties.deviceName;
    info.type = props.properties.deviceType;
    info.api_version = props.properties.apiVersion;
    info.driver = std::string(driver.driverName) + " " + driver.driverInfo;
    info.timestamp_period_ns = props.properties.limits.timestampPeriod;
    info.features.timestamps = props.properties.limits.timestampComputeAndGraphics == VK_TRUE;
    info.subgroup_size = props11.subgroupSize;
    info.max_compute_shared_bytes = props.properties.limits.maxComputeSharedMemorySize;

    VkPhysicalDeviceVulkan11Features f11{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_1_FEATURES};
    VkPhysicalDeviceVulkan12Features f12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES, &f11};
    VkPhysicalDeviceFeatures2 features{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2, &f12};
    vkGetPhysicalDeviceFeatures2(pd, &features);
    info.features.descriptor_indexing =
        f12.descriptorIndexing && f12.runtimeDescriptorArray && f12.descriptorBindingPartiallyBound &&
        f12.shaderSampledImageArrayNonUniformIndexing && f12.descriptorBindingSampledImageUpdateAfterBind;
    info.features.shader_float16 = f12.shaderFloat16 == VK_TRUE;
    info.features.storage_16bit = f11.storageBuffer16BitAccess == VK_TRUE;

    const auto exts = device_extensions(pd);
    info.features.cooperative_matrix = has_extension(exts, "VK_NV_cooperative_matrix");
    info.features.cooperative_matrix_khr = has_extension(exts, VK_KHR_COOPERATIVE_MATRIX_EXTENSION_NAME);
    info.features.ray_query = has_extension(exts, "VK_KHR_ray_query");
    info.features.swapchain = has_extension(exts, VK_KHR_SWAPCHAIN_EXTENSION_NAME);

    VkPhysicalDeviceMemoryProperties mem;
    vkGetPhysicalDeviceMemoryProperties(pd, &mem);
    for (uint32_t i = 0; i < mem.memoryHeapCount; ++i) {
        if (mem.memoryHeaps[i].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)
            info.device_local_bytes += mem.memoryHeaps[i].size;
    }
    return info;
}

struct InstanceSetup {
    VkInstance instance = VK_NULL_HANDLE;
    bool validation = false;
    bool debug_utils = false;
};

Result<InstanceSetup> make_instance(const ContextOptions& options, void* messenger_info_chain) {
    InstanceSetup setup;
    setup.validation = options.validation || (options.validation_from_env && env_flag("HIMALAYA_VALIDATION"));

    uint32_t count = 0;
    vkEnumerateInstanceExtensionProperties(nullptr, &count, nullptr);
    std::vector<VkExtensionProperties> available(count);
    vkEnumerateInstanceExtensionProperties(nullptr, &count, available.data());

    std::vector<const char*> extensions;
    for (const auto& e : options.instance_extensions) {
        if (!has_extension(available, e.c_str())) {
            return make_error(ErrorCode::kUnsupported, "Vulkan instance extension " + e + " is not available");
        }
        extensions.push_back(e.c_str());
    }
    // Window hosts: lets surfaces list HDR color spaces (scRGB, HDR10); SwapchainOptions::hdr picks.
    if (!options.instance_extensions.empty() && has_extension(available, VK_EXT_SWAPCHAIN_COLOR_SPACE_EXTENSION_NAME)) {
        extensions.push_back(VK_EXT_SWAPCHAIN_COLOR_SPACE_EXTENSION_NAME);
    }
    if (has_extension(available, VK_EXT_DEBUG_UTILS_EXTENSION_NAME)) {
        extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
        setup.debug_utils = true;
    }
    VkInstanceCreateFlags flags = 0;
    if (has_extension(available, VK_KHR_PORTABILITY_ENUMERATION_EXTENSION_NAME)) {
        extensions.push_back(VK_KHR_PORTABILITY_ENUMERATION_EXTENSION_NAME);
        flags |= VK_INSTANCE_CREATE_ENUMERATE_PORTABILITY_BIT_KHR;
    }

    std::vector<const char*> layers;
    if (setup.validation) {
        uint32_t layer_count = 0;
        vkEnumerateInstanceLayerProperties(&layer_count, nullptr);
        std::vector<VkLayerProperties> all(layer_count);
        vkEnumerateInstanceLayerProperties(&layer_count, all.data());
        const bool found = std::any_of(all.begin(), all.end(), [](const VkLayerProperties& l) {
            return std::strcmp(l.layerName, "VK_LAYER_KHRONOS_validation") == 0;
        });
        if (!found) {
            return make_error(ErrorCode::kNotFound,
                              "validation requested but VK_LAYER_KHRONOS_validation is not installed "
                              "(Debian package vulkan-validationlayers)");
        }
        layers.push_back("VK_LAYER_KHRONOS_validation");
    }

    VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
    app.pApplicationName = options.app_name.c_str();
    app.pEngineName = "himalaya";
    app.apiVersion = VK_API_VERSION_1_3;

    const VkValidationFeatureEnableEXT enables[] = {VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT};
    VkValidationFeaturesEXT validation_features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
    validation_features.enabledValidationFeatureCount = 1;
    validation_features.pEnabledValidationFeatures = enables;
    validation_features.pNext = setup.debug_utils ? messenger_info_chain : nullptr;

    VkInstanceCreateInfo info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
    info.flags = flags;
    info.pApplicationInfo = &app;
    info.enabledExtensionCount = uint32_t(extensions.size());
    info.ppEnabledExtensionNames = extensions.data();
    info.enabledLayerCount = uint32_t(layers.size());
    info.ppEnabledLayerNames = layers.data();
    if (setup.validation) info.pNext = &validation_features;

    const VkResult r = vkCreateInstance(&info, nullptr, &setup.instance);
    if (r == VK_ERROR_INCOMPATIBLE_DRIVER) {
        return make_error(ErrorCode::kUnsupported,
                          "no Vulkan 1.3 driver found (install mesa-vulkan-drivers for lavapipe, or a GPU driver)", r);
    }
    if (r != VK_SUCCESS) return vk_error("vkCreateInstance", r);
    return setup;
}

Result<std::vector<VkPhysicalDevice>> physical_devices(VkInstance instance) {
    uint32_t count = 0;
    HIMALAYA_VK(vkEnumeratePhysicalDevices(instance, &count, nullptr));
    std::vector<VkPhysicalDevice> list(count);
    HIMALAYA_VK(vkEnumeratePhysicalDevices(instance, &count, list.data()));
    return list;
}

int type_rank(VkPhysicalDeviceType type) {
    switch (type) {
        case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU:
            return 0;
        case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU:
            return 1;
        case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU:
            return 2;
        case VK_PHYSICAL_DEVICE_TYPE_CPU:
            return 3;
        default:
            return 4;
    }
}

}  // namespace

VKAPI_ATTR VkBool32 VKAPI_CALL debug_callback(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                              VkDebugUtilsMessageTypeFlagsEXT /*types*/,
                                              const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
    auto* ctx = static_cast<Context*>(user);
    const char* text = data && data->pMessage ? data->pMessage : "(no message)";
    if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
        ctx->validation_messages_.fetch_add(1);
        {
            std::lock_guard lock(ctx->message_mutex_);
            ctx->last_message_ = text;
        }
        if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT) {
            spdlog::error("[vulkan] {}", text);
        } else {
            spdlog::warn("[vulkan] {}", text);
        }
    }
    return VK_FALSE;
}

const char* device_type_name(VkPhysicalDeviceType type) {
    switch (type) {
        case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU:
            return "discrete GPU";
        case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU:
            return "integrated GPU";
        case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU:
            return "virtual GPU";
        case VK_PHYSICAL_DEVICE_TYPE_CPU:
            return "CPU";
        default:
            return "other";
    }
}

Result<std::vector<DeviceInfo>> enumerate_devices(const ContextOptions& options) {
    ContextOptions quiet = options;
    quiet.validation = false;
    quiet.validation_from_env = false;
    auto setup = make_instance(quiet, nullptr);
    if (!setup) return setup.error();
    auto list = physical_devices(setup->instance);
    std::vector<DeviceInfo> infos;
    if (list) {
        for (uint32_t i = 0; i < list->size(); ++i) infos.push_back(describe((*list)[i], i));
    }
    vkDestroyInstance(setup->instance, nullptr);
    if (!list) return list.error();
    return infos;
}

Result<std::unique_ptr<Context>> Context::create(const ContextOptions& options) {
    if (options.frames_in_flight < 1 || options.frames_in_flight > kMaxFramesInFlight) {
        return make_error(ErrorCode::kInvalidArgument, "frames_in_flight must be 1.." +
                                                           std::to_string(kMaxFramesInFlight) + ", got " +
                                                           std::to_string(options.frames_in_flight));
    }
    std::unique_ptr<Context> ctx(new Context());
    ctx->frames_in_flight_ = options.frames_in_flight;
    ctx->faults_ = options.faults;

    VkDebugUtilsMessengerCreateInfoEXT messenger_info{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
    messenger_info.messageSeverity =
        VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    messenger_info.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                                 VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                                 VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    messenger_info.pfnUserCallback = debug_callback;
    messenger_info.pUserData = ctx.get();

    auto setup = make_instance(options, &messenger_info);
    if (!setup) return setup.error();
    ctx->instance_ = setup->instance;
    ctx->owns_instance_ = true;
    ctx->validation_ = setup->validation;
    ctx->debug_utils_ = setup->debug_utils;

    if (ctx->validation_ && ctx->debug_utils_) {
        auto create_messenger = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
            vkGetInstanceProcAddr(ctx->instance_, "vkCreateDebugUtilsMessengerEXT"));
        if (create_messenger) HIMALAYA_VK(create_messenger(ctx->instance_, &messenger_info, nullptr, &ctx->messenger_));
    }

    auto devices = physical_devices(ctx->instance_);
    if (!devices) return devices.error();
    if (devices->empty()) {
        return make_error(ErrorCode::kNotFound, "no Vulkan device found (install mesa-vulkan-drivers for lavapipe)");
    }
    std::vector<DeviceInfo> infos;
    for (uint32_t i = 0; i < devices->size(); ++i) infos.push_back(describe((*devices)[i], i));

    std::string selector = options.device;
    if (selector.empty()) {
        if (const char* env = std::getenv("HIMALAYA_DEVICE")) selector = env;
    }
    int chosen = -1;
    if (!selector.empty()) {
        const bool numeric =
            std::all_of(selector.begin(), selector.end(), [](unsigned char c) { return std::isdigit(c); });
        if (numeric) {
            const unsigned long idx = std::strtoul(selector.c_str(), nullptr, 10);
            if (idx < infos.size()) chosen = int(idx);
        } else {
            for (const auto& d : infos) {
                if (lower(d.name).find(lower(selector)) != std::string::npos) {
                    chosen = int(d.index);
                    break;
                }
            }
        }
        if (chosen < 0) {
            std::string names;
            for (const auto& d : infos) names += (names.empty() ? "" : ", ") + std::to_string(d.index) + ": " + d.name;
            return make_error(ErrorCode::kNotFound,
                              "no Vulkan device matches '" + selector + "' (available: " + names + ")");
        }
    } else {
        for (const auto& d : infos) {
            if (d.api_version < VK_API_VERSION_1_3) continue;
            if (options.require_swapchain && !d.features.swapchain) continue;
            if (chosen < 0 || type_rank(d.type) < type_rank(infos[size_t(chosen)].type)) chosen = int(d.index);
        }
        if (chosen < 0) return make_error(ErrorCode::kUnsupported, "no Vulkan 1.3 device found");
    }
    const DeviceInfo& info = infos[size_t(chosen)];
    if (info.api_version < VK_API_VERSION_1_3) {
        return make_error(ErrorCode::kUnsupported, "device '" + info.name + "' does not support Vulkan 1.3");
    }
    ctx->physical_device_ = (*devices)[size_t(chosen)];
    ctx->info_ = info;

    uint32_t family_count = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(ctx->physical_device_, &family_count, nullptr);
    std::vector<VkQueueFamilyProperties> families(family_count);
    vkGetPhysicalDeviceQueueFamilyProperties(ctx->physical_device_, &family_count, families.data());
    int family = -1;
    for (uint32_t i = 0; i < family_count; ++i) {
        const VkQueueFlags need = VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT;
        if ((families[i].queueFlags & need) == need) {
            family = int(i);
            break;
        }
    }
    if (family < 0)
        return make_error(ErrorCode::kUnsupported, "device '" + info.name + "' has no graphics+compute queue");
    ctx->queue_family_ = uint32_t(family);

    // Features: required core 1.3 set, optional ones where present.
    VkPhysicalDeviceVulkan11Features have11{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_1_FEATURES};
    VkPhysicalDeviceVulkan12Features have12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES, &have11};
    VkPhysicalDeviceVulkan13Features have13{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES, &have12};
    VkPhysicalDeviceFeatures2 have{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2, &have13};
    vkGetPhysicalDeviceFeatures2(ctx->physical_device_, &have);
    if (!have13.dynamicRendering || !have13.synchronization2 || !have12.timelineSemaphore) {
        return make_error(
            ErrorCode::kUnsupported,
            "device '" + info.name + "' lacks dynamic rendering, synchronization2 or timeline semaphores");
    }
    VkPhysicalDeviceVulkan11Features use11{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_1_FEATURES};
    VkPhysicalDeviceVulkan12Features use12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES, &use11};
    VkPhysicalDeviceVulkan13Features use13{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES, &use12};
    VkPhysicalDeviceFeatures2 use{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2, &use13};
    use13.dynamicRendering = VK_TRUE;
    use13.synchronization2 = VK_TRUE;
    use13.maintenance4 = have13.maintenance4;  // relaxed vertex/fragment interface matching
    use12.timelineSemaphore = VK_TRUE;
    use12.shaderFloat16 = have12.shaderFloat16;
    use12.scalarBlockLayout = have12.scalarBlockLayout;
    use11.storageBuffer16BitAccess = have11.storageBuffer16BitAccess;
    if (info.features.descriptor_indexing) {
        use12.descriptorIndexing = VK_TRUE;
        use12.runtimeDescriptorArray = VK_TRUE;
        use12.descriptorBindingPartiallyBound = VK_TRUE;
        use12.shaderSampledImageArrayNonUniformIndexing = VK_TRUE;
        use12.descriptorBindingSampledImageUpdateAfterBind = VK_TRUE;
    }
    use.features.shaderInt16 = have.features.shaderInt16;
    use.features.samplerAnisotropy = have.features.samplerAnisotropy;

    std::vector<const char*> extensions;
    if (info.features.swapchain && (options.require_swapchain || !options.instance_extensions.empty())) {
        extensions.push_back(VK_KHR_SWAPCHAIN_EXTENSION_NAME);
    }
    // Cooperative matrices (the GPU UNet's fast path): VK_NV_cooperative_matrix and
    // VK_KHR_cooperative_matrix (its KHR build; both when the device has both), whose shaders also
    // declare the Vulkan memory model and fp16 arithmetic. `supported` is the extension's feature
    // query, `used` what goes into the device's chain.
    const std::vector<VkExtensionProperties> device_exts = device_extensions(ctx->physical_device_);
    auto enable_cooperative_matrix = [&](const char* name, auto& supported, auto& used) {
        if (!has_extension(device_exts, name)) return;
        VkPhysicalDeviceFeatures2 query{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2, &supported};
        vkGetPhysicalDeviceFeatures2(ctx->physical_device_, &query);
        if (!supported.cooperativeMatrix || !have12.vulkanMemoryModel || !have12.shaderFloat16) return;
        extensions.push_back(name);
        used.cooperativeMatrix = VK_TRUE;
        used.pNext = use.pNext;
        use.pNext = &used;
        use12.vulkanMemoryModel = VK_TRUE;
    };
    VkPhysicalDeviceCooperativeMatrixFeaturesNV have_cm{
        VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_COOPERATIVE_MATRIX_FEATURES_NV};
    VkPhysicalDeviceCooperativeMatrixFeaturesNV use_cm{
        VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_COOPERATIVE_MATRIX_FEATURES_NV};
    enable_cooperative_matrix(VK_NV_COOPERATIVE_MATRIX_EXTENSION_NAME, have_cm, use_cm);
    VkPhysicalDeviceCooperativeMatrixFeaturesKHR have_cm_khr{
        VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_COOPERATIVE_MATRIX_FEATURES_KHR};
    VkPhysicalDeviceCooperativeMatrixFeaturesKHR use_cm_khr{
        VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_COOPERATIVE_MATRIX_FEATURES_KHR};
    enable_cooperative_matrix(VK_KHR_COOPERATIVE_MATRIX_EXTENSION_NAME, have_cm_khr, use_cm_khr);
    const float priority = 1.0f;
    VkDeviceQueueCreateInfo queue_info{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
    queue_info.queueFamilyIndex = ctx->queue_family_;
    queue_info.queueCount = 1;
    queue_info.pQueuePriorities = &priority;
    VkDeviceCreateInfo device_info{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO, &use};
    device_info.queueCreateInfoCount = 1;
    device_info.pQueueCreateInfos = &queue_info;
    device_info.enabledExtensionCount = uint32_t(extensions.size());
    device_info.ppEnabledExtensionNames = extensions.data();
    HIMALAYA_VK(vkCreateDevice(ctx->physical_device_, &device_info, nullptr, &ctx->device_));
    ctx->owns_device_ = true;
    // From here on, features mean "enabled on this device" (see DeviceFeatures).
    ctx->info_.features.swapchain = std::find_if(extensions.begin(), extensions.end(), [](const char* e) {
                                        return std::strcmp(e, VK_KHR_SWAPCHAIN_EXTENSION_NAME) == 0;
                                    }) != extensions.end();
    ctx->info_.features.cooperative_matrix = use_cm.cooperativeMatrix == VK_TRUE;
    ctx->info_.features.cooperative_matrix_khr = use_cm_khr.cooperativeMatrix == VK_TRUE;
    ctx->info_.features.ray_query = false;
    ctx->info_.features.shader_float16 = use12.shaderFloat16 == VK_TRUE;
    ctx->info_.features.storage_16bit = use11.storageBuffer16BitAccess == VK_TRUE;
    vkGetDeviceQueue(ctx->device_, ctx->queue_family_, 0, &ctx->queue_);
    HIMALAYA_TRY(ctx->init_common());
    spdlog::debug("Vulkan device: {} ({})", info.name, device_type_name(info.type));
    return ctx;
}

Result<std::unique_ptr<Context>> Context::wrap(const ExternalHandles& handles) {
    if (!handles.instance || !handles.physical_device || !handles.device || !handles.queue) {
        return make_error(ErrorCode::kInvalidArgument,
                          "Context::wrap needs instance, physical device, device and queue");
    }
    if (handles.frames_in_flight < 1 || handles.frames_in_flight > kMaxFramesInFlight) {
        return make_error(ErrorCode::kInvalidArgument, "frames_in_flight must be 1.." +
                                                           std::to_string(kMaxFramesInFlight) + ", got " +
                                                           std::to_string(handles.frames_in_flight));
    }
    std::unique_ptr<Context> ctx(new Context());
    ctx->frames_in_flight_ = handles.frames_in_flight;
    ctx->instance_ = handles.instance;
    ctx->physical_device_ = handles.physical_device;
    ctx->device_ = handles.device;
    ctx->queue_ = handles.queue;
    ctx->queue_family_ = handles.queue_family;
    ctx->allocator_ = handles.allocator;
    ctx->info_ = describe(handles.physical_device, 0);
    const bool timestamps = ctx->info_.features.timestamps;
    ctx->info_.features = handles.enabled;  // what the host enabled, nothing guessed
    ctx->info_.features.timestamps = timestamps;
    ctx->debug_utils_ = vkGetInstanceProcAddr(handles.instance, "vkSetDebugUtilsObjectNameEXT") != nullptr;
    HIMALAYA_TRY(ctx->init_common());
    return ctx;
}

Status Context::init_common() {
    if (!allocator_) {
        VmaAllocatorCreateInfo info{};
        info.vulkanApiVersion = VK_API_VERSION_1_3;
        info.instance = instance_;
        info.physicalDevice = physical_device_;
        info.device = device_;
        HIMALAYA_VK(vmaCreateAllocator(&info, &allocator_));
        owns_allocator_ = true;
    }
    VkPipelineCacheCreateInfo cache_info{VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO};
    HIMALAYA_VK(vkCreatePipelineCache(device_, &cache_info, nullptr, &pipeline_cache_));

    VkSemaphoreTypeCreateInfo type_info{VK_STRUCTURE_TYPE_SEMAPHORE_TYPE_CREATE_INFO};
    type_info.semaphoreType = VK_SEMAPHORE_TYPE_TIMELINE;
    VkSemaphoreCreateInfo sem_info{VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO, &type_info};
    HIMALAYA_VK(vkCreateSemaphore(device_, &sem_info, nullptr, &timeline_));

    if (debug_utils_) {
        set_name_fn_ = reinterpret_cast<PFN_vkSetDebugUtilsObjectNameEXT>(
            vkGetInstanceProcAddr(instance_, "vkSetDebugUtilsObjectNameEXT"));
        begin_label_fn_ = reinterpret_cast<PFN_vkCmdBeginDebugUtilsLabelEXT>(
            vkGetInstanceProcAddr(instance_, "vkCmdBeginDebugUtilsLabelEXT"));
        end_label_fn_ = reinterpret_cast<PFN_vkCmdEndDebugUtilsLabelEXT>(
            vkGetInstanceProcAddr(instance_, "vkCmdEndDebugUtilsLabelEXT"));
    }
    return {};
}

Context::~Context() {
    if (device_) {
        vkDeviceWaitIdle(device_);
        std::vector<std::pair<SubmissionPoint, std::function<void()>>> pending;
        {
            std::lock_guard lock(deferred_mutex_);
            pending.swap(deferred_);
        }
        for (auto& [value, fn] : pending) fn();
        if (timeline_) vkDestroySemaphore(device_, timeline_, nullptr);
        if (pipeline_cache_) vkDestroyPipelineCache(device_, pipeline_cache_, nullptr);
        if (owns_allocator_ && allocator_) vmaDestroyAllocator(allocator_);
        if (owns_device_) vkDestroyDevice(device_, nullptr);
    }
    if (owns_instance_ && instance_) {
        if (messenger_) {
            auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
                vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
            if (destroy) destroy(instance_, messenger_, nullptr);
        }
        vkDestroyInstance(instance_, nullptr);
    }
}

std::string Context::last_validation_message() const {
    std::lock_guard lock(message_mutex_);
    return last_message_;
}

Result<uint64_t> Context::submit(std::span<const VkCommandBufferSubmitInfo> command_buffers,
                                 std::span<const VkSemaphoreSubmitInfo> waits,
                                 std::span<const VkSemaphoreSubmitInfo> signals) {
    std::lock_guard lock(submit_mutex_);
    const uint64_t value = submitted_.load() + 1;
    std::vector<VkSemaphoreSubmitInfo> all_signals(signals.begin(), signals.end());
    VkSemaphoreSubmitInfo own{VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO};
    own.semaphore = timeline_;
    own.value = value;
    own.stageMask = VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT;
    all_signals.push_back(own);
    VkSubmitInfo2 info{VK_STRUCTURE_TYPE_SUBMIT_INFO_2};
    info.waitSemaphoreInfoCount = uint32_t(waits.size());
    info.pWaitSemaphoreInfos = waits.data();
    info.commandBufferInfoCount = uint32_t(command_buffers.size());
    info.pCommandBufferInfos = command_buffers.data();
    info.signalSemaphoreInfoCount = uint32_t(all_signals.size());
    info.pSignalSemaphoreInfos = all_signals.data();
    const bool injected = faults_.device_lost_at_submit != 0 && value >= faults_.device_lost_at_submit;
    const VkResult r = injected ? VK_ERROR_DEVICE_LOST : vkQueueSubmit2(queue_, 1, &info, VK_NULL_HANDLE);
    if (r != VK_SUCCESS) {
        Error e = vk_error("vkQueueSubmit2", r);
        if (injected) e.message += " (injected fault)";
        return e;
    }
    submitted_.store(value);
    return value;
}

Status Context::wait(uint64_t value, uint64_t timeout_ns) const {
    VkSemaphoreWaitInfo info{VK_STRUCTURE_TYPE_SEMAPHORE_WAIT_INFO};
    info.semaphoreCount = 1;
    info.pSemaphores = &timeline_;
    info.pValues = &value;
    const VkResult r = vkWaitSemaphores(device_, &info, timeout_ns);
    if (r == VK_TIMEOUT) return make_error(ErrorCode::kVulkanError, "timed out waiting for the GPU", r);
    if (r != VK_SUCCESS) return vk_error("vkWaitSemaphores", r);
    return {};
}

uint64_t Context::completed_value() const {
    uint64_t value = 0;
    vkGetSemaphoreCounterValue(device_, timeline_, &value);
    return value;
}

Status Context::wait_idle() {
    {
        std::lock_guard lock(submit_mutex_);
        HIMALAYA_VK(vkQueueWaitIdle(queue_));
    }
    collect();
    return {};
}

void Context::begin_host_submission(uint64_t value) {
    host_pending_.store(std::max(value, host_pending_.load()));
}

void Context::set_host_timeline(VkSemaphore timeline) {
    host_timeline_.store(timeline);
}

void Context::host_completed(uint64_t value) {
    host_reported_.store(std::max(value, host_reported_.load()));
}

uint64_t Context::host_completed_value() const {
    uint64_t value = host_reported_.load();
    if (VkSemaphore timeline = host_timeline_.load()) {
        uint64_t counter = 0;
        if (vkGetSemaphoreCounterValue(device_, timeline, &counter) == VK_SUCCESS) value = std::max(value, counter);
    }
    return value;
}

SubmissionPoint Context::recording_point() const {
    const uint64_t host = host_pending_.load();
    // Without host frames, the frame being recorded is the next own submission.
    return {host ? submitted_.load() : submitted_.load() + 1, host};
}

SubmissionPoint Context::submitted_point() const {
    return {submitted_.load(), host_pending_.load()};
}

bool Context::reached(const SubmissionPoint& point) const {
    if (point.own > 0 && completed_value() < point.own) return false;
    return point.host == 0 || host_completed_value() >= point.host;
}

void Context::defer_destroy(std::function<void()> destroy) {
    const SubmissionPoint point = recording_point();
    std::lock_guard lock(deferred_mutex_);
    deferred_.emplace_back(point, std::move(destroy));
}

void Context::collect() {
    const uint64_t done = completed_value();
    const uint64_t host_done = host_completed_value();
    std::vector<std::function<void()>> due;
    {
        std::lock_guard lock(deferred_mutex_);
        auto it = std::stable_partition(deferred_.begin(), deferred_.end(), [&](const auto& entry) {
            return entry.first.own > done || (entry.first.host != 0 && entry.first.host > host_done);
        });
        for (auto i = it; i != deferred_.end(); ++i) due.push_back(std::move(i->second));
        deferred_.erase(it, deferred_.end());
    }
    for (auto& fn : due) fn();
}

void Context::set_name(VkObjectType type, uint64_t handle, const char* name) const {
    if (!set_name_fn_ || !name) return;
    VkDebugUtilsObjectNameInfoEXT info{VK_STRUCTURE_TYPE_DEBUG_UTILS_OBJECT_NAME_INFO_EXT};
    info.objectType = type;
    info.objectHandle = handle;
    info.pObjectName = name;
    set_name_fn_(device_, &info);
}

void Context::begin_label(VkCommandBuffer cmd, const char* name, const float color[4]) const {
    if (!begin_label_fn_) return;
    VkDebugUtilsLabelEXT label{VK_STRUCTURE_TYPE_DEBUG_UTILS_LABEL_EXT};
    label.pLabelName = name;
    for (int i = 0; i < 4; ++i) label.color[i] = color[i];
    begin_label_fn_(cmd, &label);
}

void Context::end_label(VkCommandBuffer cmd) const {
    if (end_label_fn_) end_label_fn_(cmd);
}

}  // namespace himalaya::rhi
