liod_add_tool(liod-decode SOURCES main.cpp
              DEPS liod_drivers_sensor liod_drivers_io liod_dataset nlohmann_json::nlohmann_json)
target_include_directories(liod-decode PRIVATE ${PROJECT_SOURCE_DIR}/tools)
