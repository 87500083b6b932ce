# Command-line tools. Each is a thin main over the module libraries.
add_subdirectory(liod-sim)
add_subdirectory(liod-eval)
add_subdirectory(liod-replay)
foreach(tool liod-decode liod-echo liod-udp-replay)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${tool}/CMakeLists.txt)
    add_subdirectory(${tool})
  endif()
endforeach()
