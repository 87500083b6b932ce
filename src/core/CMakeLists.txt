liod_add_library(liod_core SOURCES pose.cpp nav_state.cpp imu_propagator.cpp deskew.cpp point_to_plane.cpp iekf.cpp imu_initializer.cpp DEPS liod_math)
target_sources(liod_core PRIVATE ikd_tree.cpp)
target_sources(liod_core PRIVATE point_filter.cpp scan_imu_sync.cpp odometry.cpp)
target_link_libraries(liod_core PUBLIC Threads::Threads)
