liod_add_tool(liod-eval SOURCES main.cpp
              DEPS liod_dataset liod_eval liod_plot nlohmann_json::nlohmann_json)
target_link_libraries(liod-eval PRIVATE liod_setup)
