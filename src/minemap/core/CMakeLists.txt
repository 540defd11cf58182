minemap_module(core DEPS spdlog::spdlog)
