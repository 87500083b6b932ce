find_package(GTest REQUIRED)
include(GoogleTest)

# Real captures live beside the checkout (../shared/data/real); tests read them in place.
set(LIOD_REAL_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data/real" CACHE PATH
    "Folder of the real sensor captures (shared/data/real)")

# liod_add_test(NAME SOURCES ... DEPS ... LABELS ...): one GoogleTest executable; every TEST in it
# becomes a ctest test carrying the labels. LIOD_REAL_DATA_DIR is passed as a compile definition.
function(liod_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gmock GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE LIOD_REAL_DATA_DIR="${LIOD_REAL_DATA_DIR}"
                                             LIOD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  liod_configure_target(${name})
  # gtest_discover_tests splits property lists on ';', so the labels travel as one label joined
  # by '+' ("unit+math"); ctest -L takes a regular expression, so `ctest -L math` still selects.
  string(REPLACE ";" "+" labels "${ARG_LABELS}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS "${labels}" TIMEOUT ${ARG_TIMEOUT})
endfunction()

# The module boundary (issue 13): the modules that do not use the estimator include neither its
# headers nor link it. The link closure of their libraries is taken here, at configure time, into
# a file that tests/check_modules.cmake reads along with the sources.
set(LIOD_NO_CORE_TARGETS liod_types liod_drivers_io liod_drivers_ouster liod_drivers_velodyne
    liod_drivers_hesai liod_drivers_livox liod_drivers_xsens liod_drivers_xsens_usb
    liod_drivers_can liod_drivers_sensor liod_publish liod_sim liod_simwire liod_dataset
    liod_eval liod_plot liod_runtime)
# The targets `target` links, directly or through other targets (generator expressions other
# than $<LINK_ONLY:...> and non-target items such as -pthread are left out).
function(liod_link_closure target out_var)
  set(seen "")
  set(todo ${target})
  while(todo)
    list(POP_FRONT todo current)
    get_target_property(type ${current} TYPE)
    set(links "")
    if(NOT type STREQUAL "INTERFACE_LIBRARY")
      get_target_property(direct ${current} LINK_LIBRARIES)
      if(direct)
        list(APPEND links ${direct})
      endif()
    endif()
    get_target_property(iface ${current} INTERFACE_LINK_LIBRARIES)
    if(iface)
      list(APPEND links ${iface})
    endif()
    foreach(item IN LISTS links)
      string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" item "${item}")
      if(TARGET ${item} AND NOT item IN_LIST seen)
        list(APPEND seen ${item})
        list(APPEND todo ${item})
      endif()
    endforeach()
  endwhile()
  set(${out_var} ${seen} PARENT_SCOPE)
endfunction()
set(liod_links_file ${CMAKE_CURRENT_BINARY_DIR}/module_links.cmake)
set(liod_links_text "set(LIOD_NO_CORE_TARGETS ${LIOD_NO_CORE_TARGETS})\n")
foreach(target IN LISTS LIOD_NO_CORE_TARGETS)
  if(TARGET ${target})
    liod_link_closure(${target} closure)
    string(APPEND liod_links_text "set(LIOD_LINKS_${target} ${closure})\n")
  endif()
endforeach()
file(WRITE ${liod_links_file} "${liod_links_text}")
add_test(NAME ModuleBoundaries.NoEstimatorBelowIt
         COMMAND ${CMAKE_COMMAND} -DLIOD_SOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -DLIOD_LINKS_FILE=${liod_links_file} -P ${CMAKE_CURRENT_SOURCE_DIR}/check_modules.cmake)
set_tests_properties(ModuleBoundaries.NoEstimatorBelowIt PROPERTIES LABELS "unit+modules")

add_subdirectory(unit)
add_subdirectory(integration)

# Layout rules of issue 13 (tools/check-layout): no tools/ header included by a library, no
# function over 120 lines; and the checker's own tests (tests/layout/).
find_package(Python3 COMPONENTS Interpreter REQUIRED)
add_test(NAME LayoutCheck.Tree
         COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/tools/check-layout
                 --root ${PROJECT_SOURCE_DIR})
add_test(NAME LayoutCheck.CheckerSelfTest
         COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/layout/test_check_layout.py)
set_tests_properties(LayoutCheck.Tree LayoutCheck.CheckerSelfTest
                     PROPERTIES LABELS "unit+layout" TIMEOUT 120)
# Tests against real peers (Fast DDS reader, QEMU guest with vcan, ...), added as they appear.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/interop/CMakeLists.txt)
  add_subdirectory(interop)
endif()
if(LIOD_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
