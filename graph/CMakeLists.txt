# Render graph (derived sync2 barriers), the seed's descriptor model and frame resources, transfers.
himalaya_module(graph PUBLIC himalaya::rhi glm::glm PRIVATE spdlog::spdlog)
