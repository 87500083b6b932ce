liod_add_test(test_drivers_velodyne
  SOURCES test_velodyne.cpp
  DEPS liod_drivers_velodyne liod_drivers_io
  LABELS unit drivers)
