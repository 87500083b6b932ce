# Sensor decoders (pure functions over byte spans) and transports. Each vendor or transport is its
# own library: liod_drivers_<name>, depending on liod_types only (transports on system libraries).
foreach(part io ouster velodyne hesai livox xsens can sensor)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
