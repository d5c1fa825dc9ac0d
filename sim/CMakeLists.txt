omniloc_module(sim
  SOURCES src/plant.cpp src/reference.cpp src/scenario.cpp src/config.cpp src/simulator.cpp src/writer.cpp
  PUBLIC_DEPS omniloc::data
  PRIVATE_DEPS fmt::fmt nlohmann_json::nlohmann_json)
