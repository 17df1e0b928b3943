# OpenColorIO display transforms baked into the TonemappingPass's 3D LUT (optional: only built when
# Debian's libopencolorio-dev is installed; himalaya::post never needs it).
himalaya_module(ocio DIR passes/ocio PUBLIC himalaya::post PRIVATE OpenColorIO::OpenColorIO)
