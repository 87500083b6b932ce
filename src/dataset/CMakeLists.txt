# File formats: trajectories (TUM, KITTI, EuRoC), binary PCD scans, IMU CSV, simulator recordings.
liod_add_library(liod_dataset
  SOURCES
    trajectory_io.cpp                  # TUM / KITTI / EuRoC trajectories
    pcd.cpp imu_csv.cpp recording.cpp  # scans, IMU streams, recording directories
    map_file.cpp                       # maps: tiled binary PCD, atomic writes
  DEPS liod_types
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
