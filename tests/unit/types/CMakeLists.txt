liod_add_test(test_pose SOURCES test_pose.cpp DEPS liod_types LABELS unit types)
liod_add_test(test_nav_state SOURCES test_nav_state.cpp DEPS liod_types LABELS unit types)
