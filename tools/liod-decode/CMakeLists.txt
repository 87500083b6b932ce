liod_add_tool(liod-decode SOURCES main.cpp
              DEPS liod_drivers_sensor liod_drivers_io liod_dataset nlohmann_json::nlohmann_json)
target_link_libraries(liod-decode PRIVATE liod_setup)
