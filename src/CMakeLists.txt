# Module libraries. Dependencies point one way:
#   tools -> eval, plot, dataset, sim -> core -> math
add_subdirectory(math)
add_subdirectory(core)
add_subdirectory(sim)
add_subdirectory(dataset)
add_subdirectory(eval)
add_subdirectory(config)
