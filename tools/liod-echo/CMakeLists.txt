liod_add_tool(liod-echo SOURCES main.cpp DEPS liod_publish liod_dataset)
target_include_directories(liod-echo PRIVATE ${PROJECT_SOURCE_DIR}/tools)
