# Recorded ROS messages without ROS (issue 18): the ROS 1 bag reader (bz2 / lz4 chunks) and the
# message decoders. (Minimal on the ros1bag branch; the rosbag2 branch adds sqlite3 and MCAP.)
find_library(LIOD_BZ2_LIBRARY bz2 REQUIRED)
find_library(LIOD_LZ4_LIBRARY lz4 REQUIRED)
liod_add_library(liod_bag
  SOURCES
    open_bag.cpp
    ros1_bag.cpp        # ROS 1 bags, format 2.0
    ros_messages.cpp    # PointCloud2, Livox CustomMsg, Imu, packet messages
  DEPS liod_types
  PRIVATE_DEPS ${LIOD_BZ2_LIBRARY} ${LIOD_LZ4_LIBRARY})
target_compile_definitions(liod_bag PUBLIC LIOD_BAG_HAVE_ROS1)
