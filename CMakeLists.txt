cmake_minimum_required(VERSION 3.25)
project(liod VERSION 0.1.0 DESCRIPTION "LiDAR-inertial odometry daemon" LANGUAGES CXX)

# A Release build unless the user asked for another one.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  set_property(CACHE CMAKE_BUILD_TYPE PROPERTY STRINGS Debug Release RelWithDebInfo MinSizeRel)
endif()

option(LIOD_BUILD_TESTS "Build the unit and integration tests" ON)
option(LIOD_BUILD_BENCHMARKS "Build the Google Benchmark benchmarks" ON)
option(LIOD_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)
option(LIOD_NATIVE "Compile with -march=native (the binary then only runs on this CPU)" OFF)
set(LIOD_SANITIZER "" CACHE STRING "Sanitizers: empty, 'address' (ASan+UBSan) or 'thread' (TSan)")
set_property(CACHE LIOD_SANITIZER PROPERTY STRINGS "" address thread)
# What `--version` prints (src/setup/version.cpp.in); tools/package sets it from the package version.
set(LIOD_VERSION ${PROJECT_VERSION} CACHE STRING "The version the daemon and the tools report")

set(CMAKE_CXX_STANDARD 23)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

if(CMAKE_INSTALL_PREFIX_INITIALIZED_TO_DEFAULT)
  set(CMAKE_INSTALL_PREFIX /usr CACHE PATH "Install prefix" FORCE)
endif()
include(GNUInstallDirs)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
find_package(yaml-cpp REQUIRED)
# Debian 12's yaml-cpp 0.7 exports the target `yaml-cpp`; 0.8 and later `yaml-cpp::yaml-cpp`.
if(TARGET yaml-cpp::yaml-cpp)
  set(LIOD_YAML_CPP_TARGET yaml-cpp::yaml-cpp)
else()
  set(LIOD_YAML_CPP_TARGET yaml-cpp)
endif()

# Per-target settings: warnings, sanitizers, architecture. Every liod target calls this.
function(liod_configure_target target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                           -Wno-sign-conversion -Wnon-virtual-dtor -Wold-style-cast
                                           -Woverloaded-virtual)
  if(LIOD_WARNINGS_AS_ERRORS)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(LIOD_NATIVE)
    target_compile_options(${target} PRIVATE -march=native)
  endif()
  if(LIOD_SANITIZER STREQUAL "address")
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer
                                             -fno-sanitize-recover=undefined)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  elseif(LIOD_SANITIZER STREQUAL "thread")
    target_compile_options(${target} PRIVATE -fsanitize=thread -fno-omit-frame-pointer)
    target_link_options(${target} PRIVATE -fsanitize=thread)
  elseif(NOT LIOD_SANITIZER STREQUAL "")
    message(FATAL_ERROR "LIOD_SANITIZER must be empty, 'address' or 'thread', not '${LIOD_SANITIZER}'")
  endif()
endfunction()

# A library of one module: liod_add_library(NAME SOURCES ... DEPS ...). Public headers live in
# include/liod/<module>/; dependencies are PUBLIC target links, so the module graph is the link graph.
function(liod_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(${name} ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                            $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  liod_configure_target(${name})
endfunction()

# An installed executable: liod_add_tool(NAME SOURCES ... DEPS ... [COMPONENT daemon]). The install
# component is the Debian package it goes into (tools/package): `daemon` -> liod (what a robot
# runs), the default `tools` -> liod-tools (simulation, evaluation, replay; may need cairo).
function(liod_add_tool name)
  cmake_parse_arguments(ARG "" "COMPONENT" "SOURCES;DEPS" ${ARGN})
  if(NOT ARG_COMPONENT)
    set(ARG_COMPONENT tools)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  liod_configure_target(${name})
  install(TARGETS ${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT ${ARG_COMPONENT})
  set_property(GLOBAL APPEND PROPERTY LIOD_INSTALLED_TOOLS ${name})
endfunction()

add_subdirectory(src)
add_subdirectory(drivers)
add_subdirectory(tools)

# Installation: binaries (liod_add_tool), the systemd unit, the configuration in /etc/liod (the
# daemon's default path: liod.yaml and the Cyclone DDS configuration the unit names) and the
# example configurations. The default prefix is /usr (as the Debian package installs it) and the
# unit names the binary's installed path; -DCMAKE_INSTALL_PREFIX=... still overrides. Components:
# `daemon` (package liod) and `tools` (package liod-tools); tools/package builds both packages.
set(LIOD_INSTALL_BINDIR ${CMAKE_INSTALL_FULL_BINDIR})
if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  set(LIOD_INSTALL_CONFDIR /etc/liod)
else()
  set(LIOD_INSTALL_CONFDIR ${CMAKE_INSTALL_FULL_SYSCONFDIR}/liod)
endif()
configure_file(systemd/liod.service.in ${PROJECT_BINARY_DIR}/systemd/liod.service @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/systemd/liod.service DESTINATION lib/systemd/system
        COMPONENT daemon)
install(FILES config/liod.yaml config/cyclonedds.xml DESTINATION ${LIOD_INSTALL_CONFDIR}
        COMPONENT daemon)
install(FILES config/liod.yaml config/ouster.yaml config/sim-os1-64.yaml config/vlp16-xsens.yaml
              config/vlp16-can.yaml config/mid360.yaml config/xt32-can.yaml
        DESTINATION ${CMAKE_INSTALL_DATADIR}/liod/config COMPONENT daemon)
install(FILES README.md DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/liod COMPONENT daemon)

if(LIOD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
