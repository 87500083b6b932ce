liod_add_tool(liod-sim SOURCES main.cpp DEPS liod_sim liod_dataset nlohmann_json::nlohmann_json Threads::Threads)
target_include_directories(liod-sim PRIVATE ${PROJECT_SOURCE_DIR}/tools)
