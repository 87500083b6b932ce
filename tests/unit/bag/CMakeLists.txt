# ROS bags (issue 18): the ROS 1 reader on the real Ouster bag and on bags written by the test
# (none / bz2 / lz4 chunks, unindexed, truncated), the message decoders in both encodings.
liod_add_test(test_ros1_bag SOURCES test_ros1_bag.cpp test_ros_messages.cpp
              DEPS liod_bag liod_drivers_sensor bz2 lz4 LABELS unit bag TIMEOUT 60)
