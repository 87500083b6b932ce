# Velodyne VLP-16 / VLP-32C / HDL-32E decoder. yaml-cpp (calibration files) stays private.
liod_add_library(liod_drivers_velodyne
  SOURCES
    calibration.cpp  # ros-drivers YAML, built-in default tables, rings
    decoder.cpp      # data packets -> points, timing, azimuth interpolation
    scan_assembler.cpp  # packets -> sweeps, stream counters
    position.cpp     # position packets, GPRMC
    identify.cpp     # which model sent the packets (lidar.model: auto)
  DEPS liod_types
  PRIVATE_DEPS ${LIOD_YAML_CPP_TARGET})
