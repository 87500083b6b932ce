# Velodyne VLP-16 / VLP-32C / HDL-32E decoder. yaml-cpp (calibration files) stays private.
find_package(yaml-cpp REQUIRED)
# Debian 12's yaml-cpp 0.7 exports the target `yaml-cpp`; 0.8 and later `yaml-cpp::yaml-cpp`.
if(TARGET yaml-cpp::yaml-cpp)
  set(LIOD_VELODYNE_YAML_TARGET yaml-cpp::yaml-cpp)
else()
  set(LIOD_VELODYNE_YAML_TARGET yaml-cpp)
endif()
liod_add_library(liod_drivers_velodyne
  SOURCES
    calibration.cpp  # ros-drivers YAML, built-in default tables, rings
    decoder.cpp      # data packets -> points, timing, azimuth interpolation
    scan_assembler.cpp  # packets -> sweeps, stream counters
    position.cpp     # position packets, GPRMC
  DEPS liod_core
  PRIVATE_DEPS ${LIOD_VELODYNE_YAML_TARGET})
