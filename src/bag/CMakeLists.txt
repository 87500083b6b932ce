# Recorded ROS message logs without ROS: rosbag2 sqlite3 and MCAP readers and writers, ROS 1 /
# CDR message cursors. A plain file-format library: no threads, no clocks.
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
pkg_check_modules(LIBZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LIBLZ4 REQUIRED IMPORTED_TARGET liblz4)
liod_add_library(liod_bag
  SOURCES
    open_bag.cpp                    # open_bag / is_bag / find_topic, rosbag2 directories
    sqlite_bag.cpp                  # rosbag2 sqlite3 reader
    mcap_bag.cpp mcap_format.cpp    # MCAP reader, framing, CRC, zstd / lz4
    bag_writer.cpp                  # MCAP and rosbag2 sqlite3 writers
  PRIVATE_DEPS PkgConfig::SQLITE3 PkgConfig::LIBZSTD PkgConfig::LIBLZ4 ${LIOD_YAML_CPP_TARGET})
