liod_add_test(test_drivers_xsens
  SOURCES test_xbus.cpp test_mtdata2_real.cpp test_mtdata2_roundtrip.cpp test_sample_stream.cpp
          test_session.cpp test_xbus_log.cpp
  DEPS liod_drivers_xsens
  LABELS unit drivers)

liod_add_test(test_drivers_xsens_serial
  SOURCES test_serial_pty.cpp
  DEPS liod_drivers_xsens util Threads::Threads
  LABELS unit drivers serial)
