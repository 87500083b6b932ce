# liod-sim's sensor output as the devices send it: Ouster, Velodyne, Livox and Hesai UDP packets
# (through the drivers' own encoders) and external-IMU logs (candump, Xbus byte log). A library
# of its own, so that liod-sim is a thin main and the tests link what they check. WireRecording
# (wire_recording.hpp) is one recording's pcap and side files, fed sweeps in any order.
liod_add_library(liod_simwire
  SOURCES ouster_wire.cpp velodyne_wire.cpp livox_wire.cpp hesai_wire.cpp imu_logs.cpp
          wire_recording.cpp packet_grid.cpp
  DEPS liod_sim liod_drivers_ouster liod_drivers_velodyne liod_drivers_livox liod_drivers_hesai
       liod_drivers_can liod_drivers_xsens liod_drivers_io nlohmann_json::nlohmann_json)
