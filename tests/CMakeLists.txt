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
