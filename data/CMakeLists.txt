omniloc_module(data
  SOURCES
    src/error.cpp src/csv.cpp src/yaml_fields.cpp src/yaml_screen.cpp src/platform.cpp src/encoders.cpp
    src/frames.cpp src/trajectory.cpp src/camera.cpp src/calibration.cpp src/dataset.cpp
    src/metrics.cpp src/optiodom.cpp
  PUBLIC_DEPS Eigen3::Eigen mrpt::poses
  PRIVATE_DEPS opencv_core fmt::fmt nlohmann_json::nlohmann_json)
add_subdirectory(render)
