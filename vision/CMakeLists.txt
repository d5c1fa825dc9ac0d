omniloc_module(vision PUBLIC_DEPS omniloc::data)
