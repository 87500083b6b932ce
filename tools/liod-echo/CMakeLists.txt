liod_add_tool(liod-echo SOURCES main.cpp DEPS liod_publish liod_dataset)
target_link_libraries(liod-echo PRIVATE liod_setup)
