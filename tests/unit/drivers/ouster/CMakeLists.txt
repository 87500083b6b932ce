liod_add_test(test_ouster_metadata SOURCES test_ouster_metadata.cpp DEPS liod_drivers_ouster
              LABELS unit drivers)
liod_add_test(test_ouster_packet SOURCES test_ouster_packet.cpp
              DEPS liod_drivers_ouster liod_drivers_io LABELS unit drivers)
liod_add_test(test_ouster_frames SOURCES test_ouster_frames.cpp
              DEPS liod_drivers_ouster liod_drivers_io LABELS unit drivers)
liod_add_test(test_ouster_digest SOURCES test_ouster_digest.cpp
              DEPS liod_drivers_ouster liod_drivers_io nlohmann_json::nlohmann_json
              LABELS unit drivers)
