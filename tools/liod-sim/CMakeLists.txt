liod_add_tool(liod-sim SOURCES main.cpp ouster_wire.cpp
              DEPS liod_sim liod_dataset liod_drivers_ouster liod_drivers_io
                   nlohmann_json::nlohmann_json Threads::Threads)
target_include_directories(liod-sim PRIVATE ${PROJECT_SOURCE_DIR}/tools)
