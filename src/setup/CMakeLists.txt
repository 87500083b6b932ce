# What the daemon and the tools share around the modules (header-only): the sensor spec from the
# config's lidar section, the Ouster extrinsic from its metadata, the CAN IMU decoder's settings
# (sensor_setup.hpp), and the command-line parser (cli.hpp). Nothing in src/ or drivers/ includes
# tools/: this is where such shared glue lives. The version (`--version` of every tool) is one
# generated source, so changing LIOD_VERSION recompiles only it.
configure_file(version.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/version.cpp @ONLY)
liod_add_library(liod_version SOURCES ${CMAKE_CURRENT_BINARY_DIR}/version.cpp)
add_library(liod_setup INTERFACE)
target_include_directories(liod_setup INTERFACE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>)
target_link_libraries(liod_setup INTERFACE liod_config liod_drivers_sensor liod_drivers_ouster
                                           liod_drivers_can liod_version liod_core liod_dataset
                                           Eigen3::Eigen)
