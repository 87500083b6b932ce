# The module boundary of issue 13, run by ctest as `cmake -P` (test ModuleBoundaries.*):
#   1. nothing in the vocabulary (liod_types) includes another liod module than types/ and math/;
#   2. nothing in the modules that do not use the estimator (drivers, publish, sim, simwire,
#      dataset, eval, runtime) includes liod/core/, liod/config/, liod/setup/ or liod/app/;
#   3. none of their libraries links liod_core or liod_config, directly or through another
#      target (the link closure is computed at configure time by tests/CMakeLists.txt and written
#      to LIOD_LINKS_FILE as `set(LIOD_LINKS_<target> ...)` plus the list LIOD_NO_CORE_TARGETS).
# Every violation is printed with its file and line (or its target); any one fails the test.
# Arguments: -DLIOD_SOURCE_DIR=<checkout> -DLIOD_LINKS_FILE=<generated file>.
cmake_minimum_required(VERSION 3.25)

if(NOT LIOD_SOURCE_DIR OR NOT LIOD_LINKS_FILE)
  message(FATAL_ERROR "check_modules.cmake: pass -DLIOD_SOURCE_DIR=... -DLIOD_LINKS_FILE=...")
endif()

set(violations 0)

# check_includes(ALLOWED regex | FORBIDDEN regex DIRS dir...): every `#include "liod/<module>/`
# in the C++ files under the folders must (ALLOWED) or must not (FORBIDDEN) match the module
# regular expression.
function(check_includes)
  cmake_parse_arguments(ARG "" "ALLOWED;FORBIDDEN" "DIRS" ${ARGN})
  set(count 0)
  set(files_seen 0)
  foreach(dir IN LISTS ARG_DIRS)
    if(NOT IS_DIRECTORY "${LIOD_SOURCE_DIR}/${dir}")
      message(SEND_ERROR "check_modules: no folder ${dir} (the check's list is out of date)")
      math(EXPR count "${count} + 1")
      continue()
    endif()
    file(GLOB_RECURSE files RELATIVE "${LIOD_SOURCE_DIR}" "${LIOD_SOURCE_DIR}/${dir}/*.hpp"
         "${LIOD_SOURCE_DIR}/${dir}/*.cpp" "${LIOD_SOURCE_DIR}/${dir}/*.h")
    foreach(file IN LISTS files)
      math(EXPR files_seen "${files_seen} + 1")
      file(STRINGS "${LIOD_SOURCE_DIR}/${file}" lines REGEX "^[ \t]*#[ \t]*include[ \t]*[\"<]liod/")
      foreach(line IN LISTS lines)
        string(REGEX REPLACE "^[ \t]*#[ \t]*include[ \t]*[\"<]liod/([^/\">]*).*$" "\\1" module
                             "${line}")
        set(bad FALSE)
        if(ARG_ALLOWED AND NOT module MATCHES "^(${ARG_ALLOWED})$")
          set(bad TRUE)
        elseif(ARG_FORBIDDEN AND module MATCHES "^(${ARG_FORBIDDEN})$")
          set(bad TRUE)
        endif()
        if(bad)
          message(SEND_ERROR "check_modules: ${file}: ${line} (module ${module} not allowed here)")
          math(EXPR count "${count} + 1")
        endif()
      endforeach()
    endforeach()
  endforeach()
  if(files_seen EQUAL 0)
    message(SEND_ERROR "check_modules: no C++ files under ${ARG_DIRS}")
    math(EXPR count "${count} + 1")
  endif()
  math(EXPR total "${violations} + ${count}")
  set(violations ${total} PARENT_SCOPE)
  message(STATUS "check_modules: ${files_seen} files under ${ARG_DIRS}: ${count} violations")
endfunction()

check_includes(ALLOWED "types|math" DIRS include/liod/types src/types)
check_includes(FORBIDDEN "core|config|setup|app"
               DIRS drivers include/liod/drivers src/publish include/liod/publish src/sim
                    include/liod/sim src/simwire include/liod/simwire src/dataset
                    include/liod/dataset src/eval include/liod/eval src/runtime
                    include/liod/runtime)

include("${LIOD_LINKS_FILE}")
if(NOT LIOD_NO_CORE_TARGETS)
  message(SEND_ERROR "check_modules: ${LIOD_LINKS_FILE} lists no targets")
  math(EXPR violations "${violations} + 1")
endif()
foreach(target IN LISTS LIOD_NO_CORE_TARGETS)
  foreach(banned liod_core liod_config)
    if(banned IN_LIST LIOD_LINKS_${target})
      message(SEND_ERROR "check_modules: ${target} links ${banned} (links: ${LIOD_LINKS_${target}})")
      math(EXPR violations "${violations} + 1")
    endif()
  endforeach()
endforeach()
list(LENGTH LIOD_NO_CORE_TARGETS n_targets)
message(STATUS "check_modules: ${n_targets} libraries checked for liod_core / liod_config links")

if(violations GREATER 0)
  message(FATAL_ERROR "check_modules: ${violations} violations of the module boundary")
endif()
