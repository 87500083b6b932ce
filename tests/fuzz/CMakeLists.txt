# libFuzzer targets for liod's decoders and parsers: a standalone CMake project configured with
# clang by tools/fuzz (it is not part of the g++ build). It compiles the needed driver and config
# sources itself, instrumented for libFuzzer with ASan and UBSan; see tests/fuzz/README.md.
cmake_minimum_required(VERSION 3.25)
project(liod_fuzz LANGUAGES CXX)

if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzz targets need clang (libFuzzer): configure with CXX=clang++")
endif()

get_filename_component(LIOD_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)
set(LIOD_REAL_DATA_DIR "${LIOD_ROOT}/../shared/data/real" CACHE PATH
    "Real captures: the targets read calibration / metadata files from here at start-up")

set(CMAKE_CXX_STANDARD 23)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE FuzzO1)
endif()
set(CMAKE_CXX_FLAGS_FUZZO1 "-O1 -gline-tables-only")

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBPCAP REQUIRED IMPORTED_TARGET libpcap)
if(TARGET yaml-cpp::yaml-cpp)
  set(LIOD_YAML_CPP_TARGET yaml-cpp::yaml-cpp)
else()
  set(LIOD_YAML_CPP_TARGET yaml-cpp)
endif()

set(LIOD_SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
set(LIOD_COVERAGE_IGNORE -fsanitize-coverage-ignorelist=${CMAKE_CURRENT_SOURCE_DIR}/coverage_ignorelist.txt)

# One instrumented static library of liod sources. compat/ comes first on the include path: it
# supplies <expected> where clang 14 cannot compile libstdc++'s.
function(liod_fuzz_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  list(TRANSFORM ARG_SOURCES PREPEND "${LIOD_ROOT}/")
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} BEFORE PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/compat)
  target_include_directories(${name} PUBLIC ${LIOD_ROOT}/include)
  # -O2 for liod's sources: at -O1 the Eigen arithmetic of e.g. the Ouster XYZ table stays
  # un-inlined and dominates each run.
  target_compile_options(${name} PUBLIC ${LIOD_SANITIZE} PRIVATE -O2 -fsanitize=fuzzer-no-link
                                                          ${LIOD_COVERAGE_IGNORE})
  target_link_options(${name} PUBLIC -fsanitize=address,undefined)
  target_link_libraries(${name} PUBLIC Eigen3::Eigen ${ARG_DEPS})
endfunction()

liod_fuzz_library(liod_fuzz_ouster
  SOURCES drivers/ouster/metadata.cpp drivers/ouster/packet.cpp drivers/ouster/xyz_lut.cpp
          drivers/ouster/imu.cpp drivers/ouster/frame_assembler.cpp
  DEPS nlohmann_json::nlohmann_json)
liod_fuzz_library(liod_fuzz_velodyne
  SOURCES drivers/velodyne/calibration.cpp drivers/velodyne/decoder.cpp
          drivers/velodyne/scan_assembler.cpp drivers/velodyne/position.cpp
  DEPS ${LIOD_YAML_CPP_TARGET})
liod_fuzz_library(liod_fuzz_hesai
  SOURCES drivers/hesai/model.cpp drivers/hesai/correction.cpp drivers/hesai/decoder.cpp
          drivers/hesai/scan_assembler.cpp)
liod_fuzz_library(liod_fuzz_livox
  SOURCES drivers/livox/packet.cpp drivers/livox/scan_assembler.cpp drivers/livox/encoder.cpp)
liod_fuzz_library(liod_fuzz_xsens SOURCES drivers/xsens/xbus.cpp drivers/xsens/mtdata2.cpp)
liod_fuzz_library(liod_fuzz_can
  SOURCES drivers/can/can_frame.cpp drivers/can/j1939.cpp drivers/can/xsens_can.cpp
          drivers/can/candump.cpp)
liod_fuzz_library(liod_fuzz_io SOURCES drivers/io/udp_datagram.cpp drivers/io/pcap_reader.cpp
                  DEPS PkgConfig::LIBPCAP)
pkg_check_modules(LIBZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LIBLZ4 REQUIRED IMPORTED_TARGET liblz4)
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
# The bag readers (fuzzed: MCAP, ROS 1, the message decoders) and the writers (the seed builder's
# MCAP files).
find_library(LIOD_BZ2_LIBRARY bz2 REQUIRED)
liod_fuzz_library(liod_fuzz_bag
  SOURCES src/bag/open_bag.cpp src/bag/sqlite_bag.cpp src/bag/mcap_bag.cpp src/bag/mcap_format.cpp
          src/bag/ros1_bag.cpp src/bag/ros_messages.cpp src/bag/bag_writer.cpp
  DEPS PkgConfig::LIBZSTD PkgConfig::LIBLZ4 PkgConfig::SQLITE3 ${LIOD_BZ2_LIBRARY}
       ${LIOD_YAML_CPP_TARGET})
target_include_directories(liod_fuzz_bag PUBLIC ${LIOD_ROOT}/src/bag)
target_compile_definitions(liod_fuzz_bag PUBLIC LIOD_BAG_HAVE_ROS1)
liod_fuzz_library(liod_fuzz_config
  SOURCES src/config/registry.cpp src/config/odometry_keys.cpp src/config/app_keys.cpp
          src/config/loader.cpp src/config/printer.cpp src/config/fastlio.cpp
  DEPS ${LIOD_YAML_CPP_TARGET})


set(LIOD_FUZZ_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
                       -Wold-style-cast)

# A libFuzzer target tests/fuzz/<name>.cpp.
function(liod_fuzz_target name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_executable(${name} ${name}.cpp)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer ${LIOD_COVERAGE_IGNORE}
                                         ${LIOD_FUZZ_WARNINGS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${name} PRIVATE LIOD_REAL_DATA_DIR="${LIOD_REAL_DATA_DIR}")
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
endfunction()

liod_fuzz_target(fuzz_ouster_lidar DEPS liod_fuzz_ouster)
liod_fuzz_target(fuzz_ouster_imu DEPS liod_fuzz_ouster)
liod_fuzz_target(fuzz_ouster_metadata DEPS liod_fuzz_ouster)
liod_fuzz_target(fuzz_velodyne DEPS liod_fuzz_velodyne)
liod_fuzz_target(fuzz_velodyne_calibration DEPS liod_fuzz_velodyne)
liod_fuzz_target(fuzz_hesai DEPS liod_fuzz_hesai)
liod_fuzz_target(fuzz_hesai_correction DEPS liod_fuzz_hesai)
liod_fuzz_target(fuzz_livox DEPS liod_fuzz_livox)
liod_fuzz_target(fuzz_xsens DEPS liod_fuzz_xsens)
liod_fuzz_target(fuzz_can DEPS liod_fuzz_can)
liod_fuzz_target(fuzz_pcap DEPS liod_fuzz_io)
liod_fuzz_target(fuzz_config DEPS liod_fuzz_config)
liod_fuzz_target(fuzz_mcap DEPS liod_fuzz_bag)
liod_fuzz_target(fuzz_ros1_bag DEPS liod_fuzz_bag)
liod_fuzz_target(fuzz_ros_messages DEPS liod_fuzz_bag)

# Seed-corpus builder (not a fuzz target): real pcap datagrams -> length-prefixed record files,
# pcap heads, simulated Livox packets, small MCAP files.
add_executable(fuzz_seeds fuzz_seeds.cpp)
target_compile_options(fuzz_seeds PRIVATE ${LIOD_FUZZ_WARNINGS})
target_link_libraries(fuzz_seeds PRIVATE liod_fuzz_io liod_fuzz_livox liod_fuzz_bag)
