liod_add_test(test_drivers_livox
  SOURCES test_livox.cpp
  DEPS liod_drivers_livox liod_sim
  LABELS unit drivers)
