# The daemon `liod`: the live pipeline (device threads -> rings -> estimator -> publisher; IMU
# sources: LiDAR built-in, Xsens serial/USB, SocketCAN) as a library, and its main (arguments,
# signals, sd_notify, journald log priorities).
pkg_check_modules(LIBSYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
find_package(Threads REQUIRED)

liod_add_library(liod_app
  SOURCES pipeline.cpp pipeline_parts.cpp estimator_stage.cpp output_stage.cpp diagnostics.cpp
          supervisor.cpp unit_drop_in.cpp
          imu_source.cpp
  DEPS liod_core liod_config liod_runtime liod_publish liod_drivers_io liod_drivers_ouster
       liod_drivers_sensor liod_drivers_xsens liod_drivers_xsens_usb liod_drivers_can
       liod_setup Threads::Threads)

liod_add_tool(liod SOURCES main.cpp DEPS liod_app liod_config liod_drivers_sensor PkgConfig::LIBSYSTEMD
              COMPONENT daemon)
target_link_libraries(liod PRIVATE liod_setup)
target_include_directories(liod PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
