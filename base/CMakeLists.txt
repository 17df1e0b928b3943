# Vocabulary of every module: Result/Error, half floats, atomic files, colour maths, CPU images and
# image-quality metrics. No Vulkan, no third-party library.
himalaya_module(base PRIVATE Threads::Threads)
