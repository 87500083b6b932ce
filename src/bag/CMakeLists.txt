# Recorded ROS message logs without ROS (issue 18): rosbag2 sqlite3, MCAP and ROS 1 bag readers,
# the MCAP and rosbag2 writers, ROS 1 / CDR message cursors and the message decoders. A plain
# file-format library: no threads, no clocks.
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
pkg_check_modules(LIBZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LIBLZ4 REQUIRED IMPORTED_TARGET liblz4)
find_library(LIOD_BZ2_LIBRARY bz2 REQUIRED)  # Debian's libbz2-dev has no pkg-config file
liod_add_library(liod_bag
  SOURCES
    open_bag.cpp                    # open_bag / is_bag / find_topic, rosbag2 directories
    sqlite_bag.cpp                  # rosbag2 sqlite3 reader
    mcap_bag.cpp mcap_format.cpp    # MCAP reader, framing, CRC, zstd / lz4
    ros1_bag.cpp                    # ROS 1 bags, format 2.0 (none / bz2 / lz4 chunks)
    bag_writer.cpp                  # MCAP and rosbag2 sqlite3 writers
    ros_messages.cpp                # PointCloud2, Livox CustomMsg, Imu, packet messages
  DEPS liod_types
  PRIVATE_DEPS PkgConfig::SQLITE3 PkgConfig::LIBZSTD PkgConfig::LIBLZ4 ${LIOD_BZ2_LIBRARY}
               ${LIOD_YAML_CPP_TARGET})
target_compile_definitions(liod_bag PUBLIC LIOD_BAG_HAVE_ROS1)
