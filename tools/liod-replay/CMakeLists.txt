liod_add_tool(liod-replay SOURCES main.cpp inputs.cpp bag_input.cpp external_imu.cpp replay_stats.cpp
              calibration_log.cpp csv_out.cpp health_log.cpp
              DEPS liod_core liod_config liod_dataset liod_drivers_io liod_drivers_ouster
                   liod_drivers_sensor liod_drivers_can liod_drivers_xsens
                   liod_eval liod_bag liod_publish liod_runtime nlohmann_json::nlohmann_json)
target_link_libraries(liod-replay PRIVATE liod_setup)
# Its own headers as "liod-replay/...".
target_include_directories(liod-replay PRIVATE ${PROJECT_SOURCE_DIR}/tools)
