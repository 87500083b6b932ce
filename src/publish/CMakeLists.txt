# DDS output, ROS 2 compatible: Cyclone DDS C API with types generated at build time by idlc from
# our own IDL (idl/, written from the ROS 2 message definitions).
enable_language(C)
find_package(CycloneDDS REQUIRED)

# The ROS 2 message types as Cyclone C types. The generated C is compiled in its own library
# without the project's C++ warning flags (it is generated code); its headers are SYSTEM includes.
set(LIOD_ROS_IDL_DIR ${CMAKE_CURRENT_SOURCE_DIR}/idl CACHE INTERNAL "liod's ROS 2 message IDL")
set(LIOD_ROS_IDL_FILES
    ${LIOD_ROS_IDL_DIR}/builtin_interfaces.idl
    ${LIOD_ROS_IDL_DIR}/std_msgs.idl
    ${LIOD_ROS_IDL_DIR}/geometry_msgs.idl
    ${LIOD_ROS_IDL_DIR}/nav_msgs.idl
    ${LIOD_ROS_IDL_DIR}/tf2_msgs.idl
    ${LIOD_ROS_IDL_DIR}/sensor_msgs.idl
    ${LIOD_ROS_IDL_DIR}/diagnostic_msgs.idl
    ${LIOD_ROS_IDL_DIR}/rmw_dds_common.idl
    CACHE INTERNAL "liod's ROS 2 message IDL files")
idlc_generate(TARGET liod_ros_idl_gen FILES ${LIOD_ROS_IDL_FILES} INCLUDES ${LIOD_ROS_IDL_DIR}
              DEFAULT_EXTENSIBILITY final)
add_library(liod_ros_idl STATIC)
target_link_libraries(liod_ros_idl PRIVATE liod_ros_idl_gen PUBLIC CycloneDDS::ddsc)
target_include_directories(liod_ros_idl SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})

liod_add_library(liod_publish
  SOURCES
    odometry_message.cpp  # estimator state -> OdometryMessage (frames, covariance), ROS names/time
    frames.cpp            # mounting, /tf_static transforms, the bounded path
    dds_publisher.cpp     # Cyclone DDS participant, topics, writers, per-message conversion
    dds_network.cpp       # domain, interface, multicast, peers: keys + environment -> Cyclone config
    dds_domain.cpp        # the host's interfaces, the environment, dds_create_domain
    dds_bind.cpp          # bind() that pins Cyclone's receive sockets to the interface
    ros_type_hash.cpp     # REP-2011 type hashes of the published messages (SHA-256 of the JSON)
    ros_graph.cpp         # ros_discovery_info: liod as a ROS 2 node
  DEPS liod_types liod_ros_idl)
