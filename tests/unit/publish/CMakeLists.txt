liod_add_test(test_odometry_message SOURCES test_odometry_message.cpp DEPS liod_publish
              LABELS unit publish)
liod_add_test(test_dds_publisher SOURCES test_dds_publisher.cpp DEPS liod_publish
              LABELS unit publish)
# liod-echo run as a separate process against DdsPublisher over loopback.
liod_add_test(test_liod_echo SOURCES test_liod_echo.cpp DEPS liod_publish liod_dataset
              LABELS integration publish)
target_compile_definitions(test_liod_echo PRIVATE LIOD_ECHO_BIN="$<TARGET_FILE:liod-echo>")
add_dependencies(test_liod_echo liod-echo)
# Replaces the global allocation functions: its own executable.
liod_add_test(test_dds_publisher_alloc SOURCES test_dds_publisher_alloc.cpp DEPS liod_publish
              LABELS unit publish)
liod_add_test(test_frames SOURCES test_frames.cpp DEPS liod_publish LABELS unit publish)
# The network plan (keys, ROS_DOMAIN_ID, CYCLONEDDS_URI) and the shipped config/cyclonedds.xml.
liod_add_test(test_dds_network SOURCES test_dds_network.cpp DEPS liod_publish
              LABELS unit publish)
# liod as a ROS 2 node: type hashes, USER_DATA, ros_discovery_info, seen by another participant.
liod_add_test(test_ros_graph SOURCES test_ros_graph.cpp DEPS liod_publish LABELS unit publish)
