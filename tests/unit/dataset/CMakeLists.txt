liod_add_test(test_trajectory_io SOURCES test_trajectory_io.cpp DEPS liod_dataset LABELS unit dataset)
liod_add_test(test_map_file SOURCES test_map_file.cpp DEPS liod_dataset LABELS unit dataset)
