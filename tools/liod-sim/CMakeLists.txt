liod_add_tool(liod-sim SOURCES main.cpp faults.cpp ros_bag.cpp
              DEPS liod_sim liod_simwire liod_dataset liod_drivers_ouster liod_drivers_velodyne
                   liod_drivers_livox liod_drivers_hesai liod_drivers_can liod_drivers_xsens
                   liod_drivers_io liod_bag nlohmann_json::nlohmann_json Threads::Threads)
target_link_libraries(liod-sim PRIVATE liod_setup)
# Its own headers as "liod-sim/...".
target_include_directories(liod-sim PRIVATE ${PROJECT_SOURCE_DIR}/tools)
