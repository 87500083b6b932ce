liod_add_test(test_pose SOURCES test_pose.cpp DEPS liod_core LABELS unit core)
