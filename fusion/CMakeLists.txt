omniloc_module(fusion PUBLIC_DEPS omniloc::odometry omniloc::vision)
