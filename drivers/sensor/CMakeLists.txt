# The sensor factory: one LidarStream interface over every vendor decoder (datagrams -> sweeps and
# IMU samples). The optional vendor libraries (built by drivers/CMakeLists.txt before this folder)
# are linked when present, so the build works with any subset of them.
set(liod_sensor_sources lidar_stream.cpp ouster_stream.cpp velodyne_stream.cpp auto_stream.cpp)
set(liod_sensor_deps liod_types liod_drivers_io liod_drivers_ouster liod_drivers_velodyne)
set(liod_sensor_defs "")
if(TARGET liod_drivers_hesai)
  list(APPEND liod_sensor_sources hesai_stream.cpp)
  list(APPEND liod_sensor_deps liod_drivers_hesai)
  list(APPEND liod_sensor_defs LIOD_HAVE_HESAI)
endif()
if(TARGET liod_drivers_livox)
  list(APPEND liod_sensor_sources livox_stream.cpp)
  list(APPEND liod_sensor_deps liod_drivers_livox)
  list(APPEND liod_sensor_defs LIOD_HAVE_LIVOX)
endif()

liod_add_library(liod_drivers_sensor
  SOURCES ${liod_sensor_sources}
  DEPS ${liod_sensor_deps})
# PUBLIC: tests and tools see which vendors known_models() lists.
target_compile_definitions(liod_drivers_sensor PUBLIC ${liod_sensor_defs})
