liod_add_test(test_drivers_hesai
  SOURCES test_hesai.cpp
  DEPS liod_drivers_hesai liod_drivers_io
  LABELS unit drivers)
