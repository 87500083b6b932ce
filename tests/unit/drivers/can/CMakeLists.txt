liod_add_test(test_drivers_can
  SOURCES
    test_j1939.cpp
    test_xsens_can.cpp
    test_imu_assembler.cpp
    test_imu_encoder.cpp
    test_candump.cpp
    test_socketcan_host.cpp
  DEPS liod_drivers_can
  LABELS unit drivers)
