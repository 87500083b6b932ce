# Fast DDS (the default middleware of ROS 2) as the peer of liod's Cyclone DDS output: the Fast DDS
# types are generated at build time by fastddsgen from the SAME IDL files as liod's (src/publish/idl).
# tools/install-deps installs libfastrtps-dev, libfastcdr-dev and fastddsgen (which brings a JRE);
# without them this test is left out with a notice instead of failing the whole configuration.
find_package(fastcdr QUIET)
find_package(fastrtps QUIET)
find_program(LIOD_FASTDDSGEN fastddsgen)
if(NOT fastcdr_FOUND OR NOT fastrtps_FOUND OR NOT LIOD_FASTDDSGEN)
  message(WARNING "Fast DDS (libfastrtps-dev, libfastcdr-dev, fastddsgen) not found: the Fast DDS "
                  "interop test is not built (run tools/install-deps)")
  return()
endif()

set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/fastdds_types)
set(gen_sources "")
set(gen_outputs "")
foreach(idl ${LIOD_ROS_IDL_FILES})
  get_filename_component(name ${idl} NAME_WE)
  list(APPEND gen_sources ${gen_dir}/${name}.cxx ${gen_dir}/${name}PubSubTypes.cxx)
  list(APPEND gen_outputs ${gen_dir}/${name}.h ${gen_dir}/${name}PubSubTypes.h)
endforeach()
add_custom_command(
  OUTPUT ${gen_sources} ${gen_outputs}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_dir}
  COMMAND ${LIOD_FASTDDSGEN} -replace -d ${gen_dir} -I ${LIOD_ROS_IDL_DIR} ${LIOD_ROS_IDL_FILES}
  DEPENDS ${LIOD_ROS_IDL_FILES}
  COMMENT "fastddsgen: Fast DDS types from liod's ROS 2 message IDL"
  VERBATIM)
# Generated code: compiled without the project's warning flags, included as SYSTEM headers
# ("fastdds_types/nav_msgsPubSubTypes.h").
add_library(liod_fastdds_types STATIC ${gen_sources})
target_include_directories(liod_fastdds_types SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(liod_fastdds_types PUBLIC fastrtps fastcdr)

# Domain 74 is this executable's own.
liod_add_test(test_fastdds_interop SOURCES test_fastdds_interop.cpp
              DEPS liod_publish liod_fastdds_types LABELS interop dds TIMEOUT 120)
# The real liod daemon (config/ouster.yaml, liod-sim's Ouster pcap replayed to its UDP ports) to
# Fast DDS readers of every stream it publishes; DDS domains 190..229 are its own.
if(TARGET liod)
  liod_add_test(test_daemon_fastdds SOURCES test_daemon_fastdds.cpp
                DEPS liod_fastdds_types liod_publish liod_config liod_dataset liod_eval
                     liod_drivers_io
                LABELS interop dds daemon TIMEOUT 120)
  target_compile_definitions(test_daemon_fastdds PRIVATE
                             LIOD_SIM_BIN="$<TARGET_FILE:liod-sim>"
                             LIOD_BIN="$<TARGET_FILE:liod>")
  add_dependencies(test_daemon_fastdds liod liod-sim)
endif()
