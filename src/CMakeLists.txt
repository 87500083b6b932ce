# Module libraries. Dependencies point one way:
#   tools -> config, eval, plot, dataset, sim -> core -> types -> math
#   drivers, publish, sim, dataset, eval -> types (not core)
add_subdirectory(math)
add_subdirectory(types)
add_subdirectory(core)
add_subdirectory(sim)
add_subdirectory(simwire)
add_subdirectory(dataset)
add_subdirectory(bag)
add_subdirectory(eval)
add_subdirectory(config)
add_subdirectory(setup)
# Runtime (rings, threads), DDS publishing and the daemon: added as their folders appear.
foreach(part runtime publish app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
