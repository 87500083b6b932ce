# liod's MCAP files read by an independent implementation: Foxglove's @mcap/core (the reference
# TypeScript reader) under node, installed beside read_mcap.mjs by tools/install-deps (npm). The
# test skips, saying why, when node or the package is missing.
liod_add_test(test_mcap_peer SOURCES test_mcap_peer.cpp
              DEPS liod_bag nlohmann_json::nlohmann_json LABELS interop bag TIMEOUT 120)
target_compile_definitions(test_mcap_peer PRIVATE
                           LIOD_MCAP_PEER_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
