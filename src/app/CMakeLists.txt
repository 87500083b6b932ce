# The daemon `liod`: the live pipeline (device threads -> rings -> estimator -> publisher; IMU
# sources: LiDAR built-in, Xsens serial/USB, SocketCAN) as a library, and its main (arguments,
# signals, sd_notify, journald log priorities).
pkg_check_modules(LIBSYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
find_package(Threads REQUIRED)

liod_add_library(liod_app
  SOURCES pipeline.cpp imu_source.cpp
  DEPS liod_core liod_config liod_runtime liod_publish liod_drivers_io liod_drivers_ouster
       liod_drivers_sensor liod_drivers_xsens liod_drivers_xsens_usb liod_drivers_can
       Threads::Threads)
# Shares the config -> sensor glue with liod-replay (tools/common/sensor_setup.hpp).
target_include_directories(liod_app PRIVATE ${PROJECT_SOURCE_DIR}/tools)

liod_add_tool(liod SOURCES main.cpp DEPS liod_app liod_config liod_drivers_sensor PkgConfig::LIBSYSTEMD)
target_include_directories(liod PRIVATE ${PROJECT_SOURCE_DIR}/tools ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(liod PRIVATE LIOD_VERSION="${PROJECT_VERSION}")
