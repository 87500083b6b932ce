liod_add_test(test_lidar_stream
  SOURCES test_lidar_stream.cpp
  DEPS liod_drivers_sensor liod_dataset
  LABELS unit drivers)

# liod-decode as a process on the real captures.
liod_add_test(test_liod_decode
  SOURCES test_liod_decode.cpp
  DEPS liod_dataset nlohmann_json::nlohmann_json
  LABELS unit drivers tools)
# Which optional vendors the tool was built with (LIOD_HAVE_HESAI / LIOD_HAVE_LIVOX).
target_compile_definitions(test_liod_decode PRIVATE
  $<TARGET_PROPERTY:liod_drivers_sensor,INTERFACE_COMPILE_DEFINITIONS>)
target_compile_definitions(test_liod_decode PRIVATE LIOD_DECODE_EXE="$<TARGET_FILE:liod-decode>")
add_dependencies(test_liod_decode liod-decode)

# The live path on loopback: replay_udp -> UdpReceiver -> LidarStream versus the pcap directly.
liod_add_test(test_live_stream
  SOURCES test_live_stream.cpp
  DEPS liod_drivers_sensor liod_drivers_io
  LABELS unit drivers)
