liod_add_tool(liod-replay SOURCES main.cpp
              DEPS liod_core liod_config liod_dataset nlohmann_json::nlohmann_json)
target_include_directories(liod-replay PRIVATE ${PROJECT_SOURCE_DIR}/tools)
