omniloc_module(sim
  SOURCES src/plant.cpp src/scenario.cpp src/config.cpp src/simulator.cpp src/writer.cpp src/video.cpp
          src/closed_loop.cpp
  PUBLIC_DEPS omniloc::data omniloc::controller opencv_core
  PRIVATE_DEPS omniloc::core omniloc::fusion omniloc::odometry omniloc::vision omniloc::render opencv_videoio opencv_imgcodecs opencv_imgproc
               fmt::fmt nlohmann_json::nlohmann_json)
