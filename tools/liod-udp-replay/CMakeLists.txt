liod_add_tool(liod-udp-replay SOURCES main.cpp DEPS liod_drivers_io Threads::Threads)
target_include_directories(liod-udp-replay PRIVATE ${PROJECT_SOURCE_DIR}/tools)
