liod_add_library(liod_drivers_ouster
  SOURCES metadata.cpp packet.cpp xyz_lut.cpp imu.cpp frame_assembler.cpp
  DEPS liod_types
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
