# Header-only mathematics below every module: SE(2) (omniloc/core/se2.h).
omniloc_module(core PUBLIC_DEPS Eigen3::Eigen)
