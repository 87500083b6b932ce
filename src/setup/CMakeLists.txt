# What the daemon and the tools share around the modules (header-only): the sensor spec from the
# config's lidar section, the Ouster extrinsic from its metadata, the CAN IMU decoder's settings
# (sensor_setup.hpp), and the command-line parser (cli.hpp). Nothing in src/ or drivers/ includes
# tools/: this is where such shared glue lives.
add_library(liod_setup INTERFACE)
target_include_directories(liod_setup INTERFACE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>)
target_link_libraries(liod_setup INTERFACE liod_config liod_drivers_sensor liod_drivers_ouster
                                           liod_drivers_can
                                           Eigen3::Eigen)
