liod_add_test(test_pose SOURCES test_pose.cpp DEPS liod_core LABELS unit core)
liod_add_test(test_ikd_tree SOURCES test_ikd_tree.cpp DEPS liod_core LABELS unit core)
liod_add_test(test_point_filter SOURCES test_point_filter.cpp DEPS liod_core LABELS unit core)
liod_add_test(test_scan_imu_sync SOURCES test_scan_imu_sync.cpp DEPS liod_core LABELS unit core)
