add_subdirectory(can)
add_subdirectory(dds)
add_subdirectory(mcap)
