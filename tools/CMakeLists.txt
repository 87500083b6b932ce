# Command-line tools. Each is a thin main over the module libraries.
add_subdirectory(liod-sim)
add_subdirectory(liod-eval)
add_subdirectory(liod-replay)
