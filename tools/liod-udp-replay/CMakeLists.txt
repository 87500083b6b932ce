liod_add_tool(liod-udp-replay SOURCES main.cpp DEPS liod_drivers_io Threads::Threads)
target_link_libraries(liod-udp-replay PRIVATE liod_setup)
