omniloc_module(controller PUBLIC_DEPS omniloc::fusion)
