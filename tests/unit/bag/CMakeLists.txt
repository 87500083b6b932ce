liod_add_test(test_bag_nebula_real SOURCES test_bag_nebula_real.cpp
              DEPS liod_bag liod_drivers_io ${LIOD_YAML_CPP_TARGET} LABELS unit bag TIMEOUT 60)
liod_add_test(test_bag_roundtrip SOURCES test_bag_roundtrip.cpp DEPS liod_bag LABELS unit bag
              TIMEOUT 60)
# ROS bags (issue 18): the ROS 1 reader on the real Ouster bag and on bags written by the test
# (none / bz2 / lz4 chunks, unindexed, truncated), the message decoders in both encodings, and the
# packet layouts against nebula's real rosbag2 bags (read with sqlite3 by the test itself).
liod_add_test(test_ros1_bag SOURCES test_ros1_bag.cpp test_ros_messages.cpp
              test_packet_messages_real.cpp
              DEPS liod_bag liod_drivers_sensor liod_drivers_io bz2 lz4 sqlite3
              LABELS unit bag TIMEOUT 60)
