# Image files: OpenEXR (single-part and multilayer), PFM, PNG; atomic writes.
himalaya_module(io PUBLIC himalaya::base PRIVATE OpenEXR::OpenEXR OpenEXR::OpenEXRCore PNG::PNG)
