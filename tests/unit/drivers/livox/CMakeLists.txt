liod_add_test(test_drivers_livox
  SOURCES test_livox.cpp
  DEPS liod_drivers_livox liod_sim
  LABELS unit drivers)
# Counts operator new calls: its own executable, so the replacement affects nothing else.
liod_add_test(test_drivers_livox_alloc
  SOURCES test_livox_alloc.cpp
  DEPS liod_drivers_livox
  LABELS unit drivers)
