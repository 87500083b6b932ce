# Whole tools run as users run them, on files in a temporary directory.
liod_add_test(test_liod_sim_tool SOURCES test_liod_sim_tool.cpp
              DEPS liod_dataset nlohmann_json::nlohmann_json LABELS integration sim TIMEOUT 300)
target_compile_definitions(test_liod_sim_tool PRIVATE LIOD_SIM_BIN="$<TARGET_FILE:liod-sim>")
add_dependencies(test_liod_sim_tool liod-sim)

liod_add_test(test_liod_replay_tool SOURCES test_liod_replay_tool.cpp
              DEPS liod_dataset liod_eval nlohmann_json::nlohmann_json LABELS integration core
              TIMEOUT 300)
target_compile_definitions(test_liod_replay_tool PRIVATE
                           LIOD_SIM_BIN="$<TARGET_FILE:liod-sim>"
                           LIOD_REPLAY_BIN="$<TARGET_FILE:liod-replay>")
add_dependencies(test_liod_replay_tool liod-sim liod-replay)
# The whole estimator on sequences simulated in-process.
liod_add_test(test_odometry SOURCES test_odometry.cpp DEPS liod_core liod_runtime liod_sim
              liod_eval LABELS integration core TIMEOUT 300)
# Steady-state heap use of Odometry::process() (replaces the global allocation functions).
liod_add_test(test_odometry_alloc SOURCES test_odometry_alloc.cpp DEPS liod_core liod_sim
              LABELS integration core TIMEOUT 120)
# liod-sim's wire-format output decoded by liod's own drivers.
liod_add_test(test_sim_wire
              SOURCES test_sim_wire.cpp
              DEPS liod_dataset liod_sim liod_simwire liod_drivers_io liod_drivers_ouster
                   liod_drivers_velodyne
                   liod_drivers_livox liod_drivers_can liod_drivers_xsens liod_drivers_sensor
              LABELS integration sim drivers TIMEOUT 300)
target_compile_definitions(test_sim_wire PRIVATE LIOD_SIM_BIN="$<TARGET_FILE:liod-sim>"
                           LIOD_REPLAY_BIN="$<TARGET_FILE:liod-replay>"
                           LIOD_DECODE_BIN="$<TARGET_FILE:liod-decode>"
                           LIOD_EVAL_BIN="$<TARGET_FILE:liod-eval>")
add_dependencies(test_sim_wire liod-sim liod-replay liod-decode liod-eval)
# liod-replay on an Ouster pcap written by liod-sim: the wire path against the direct path.
liod_add_test(test_pcap_replay SOURCES test_pcap_replay.cpp
              DEPS liod_dataset liod_eval nlohmann_json::nlohmann_json
              LABELS integration drivers TIMEOUT 300)
target_compile_definitions(test_pcap_replay PRIVATE
                           LIOD_SIM_BIN="$<TARGET_FILE:liod-sim>"
                           LIOD_REPLAY_BIN="$<TARGET_FILE:liod-replay>")
add_dependencies(test_pcap_replay liod-sim liod-replay)
# The daemon end to end on loopback: replayed Ouster UDP in, DDS odometry out, sd_notify.
if(TARGET liod AND TARGET liod-echo)
  liod_add_test(test_daemon SOURCES test_daemon.cpp
                DEPS liod_dataset liod_eval liod_drivers_io liod_publish
                LABELS integration daemon TIMEOUT 300)
  target_compile_definitions(test_daemon PRIVATE
                             LIOD_SIM_BIN="$<TARGET_FILE:liod-sim>"
                             LIOD_BIN="$<TARGET_FILE:liod>"
                             LIOD_ECHO_BIN="$<TARGET_FILE:liod-echo>"
                             LIOD_REPLAY_BIN="$<TARGET_FILE:liod-replay>")
  add_dependencies(test_daemon liod-sim liod liod-echo liod-replay)
  # The robot's frames: the IMU mounted off the base, against the base's ground truth.
  liod_add_test(test_daemon_frames SOURCES test_daemon_frames.cpp
                DEPS liod_dataset liod_eval liod_drivers_io liod_publish
                LABELS integration daemon TIMEOUT 300)
  target_compile_definitions(test_daemon_frames PRIVATE
                             LIOD_SIM_BIN="$<TARGET_FILE:liod-sim>"
                             LIOD_REPLAY_BIN="$<TARGET_FILE:liod-replay>"
                             LIOD_BIN="$<TARGET_FILE:liod>")
  add_dependencies(test_daemon_frames liod-sim liod-replay liod)
  # The live pipeline in-process under a counting allocator: no allocation on the hot path.
  liod_add_test(test_daemon_alloc SOURCES test_daemon_alloc.cpp
                DEPS liod_app liod_config liod_drivers_io LABELS integration daemon TIMEOUT 300)
  target_include_directories(test_daemon_alloc PRIVATE ${PROJECT_SOURCE_DIR}/src/app)
  target_compile_definitions(test_daemon_alloc PRIVATE LIOD_SIM_BIN="$<TARGET_FILE:liod-sim>")
  add_dependencies(test_daemon_alloc liod-sim)
  # Faults while it runs (LiDAR / IMU outages, subscribers leaving, corrupted datagrams).
  liod_add_test(test_daemon_faults SOURCES test_daemon_faults.cpp
                DEPS liod_dataset liod_eval liod_drivers_io liod_drivers_ouster liod_publish
                     nlohmann_json::nlohmann_json
                LABELS integration daemon faults TIMEOUT 300)
  target_compile_definitions(test_daemon_faults PRIVATE
                             LIOD_SIM_BIN="$<TARGET_FILE:liod-sim>"
                             LIOD_BIN="$<TARGET_FILE:liod>"
                             LIOD_REPLAY_BIN="$<TARGET_FILE:liod-replay>"
                             LIOD_FAULTS_WORK_DIR="${CMAKE_CURRENT_BINARY_DIR}/daemon_faults")
  add_dependencies(test_daemon_faults liod-sim liod liod-replay)
  # The daemon's own faults: a held UDP port, configuration files that are not files, signals.
  liod_add_test(test_daemon_net SOURCES test_daemon_net.cpp LABELS integration daemon TIMEOUT 300)
  target_compile_definitions(test_daemon_net PRIVATE LIOD_BIN="$<TARGET_FILE:liod>")
  add_dependencies(test_daemon_net liod)
endif()
# DDS on a two-NIC robot: network namespaces with veth links (root; skips otherwise), liod-echo
# as the peer.
if(TARGET liod-echo)
  liod_add_test(test_dds_netns SOURCES test_dds_netns.cpp DEPS liod_publish
                LABELS integration publish TIMEOUT 120)
  target_compile_definitions(test_dds_netns PRIVATE LIOD_ECHO_BIN="$<TARGET_FILE:liod-echo>")
  add_dependencies(test_dds_netns liod-echo)
endif()
# systemd unit and cmake --install.
if(TARGET liod)
  liod_add_test(test_install SOURCES test_install.cpp LABELS integration daemon TIMEOUT 300)
  target_compile_definitions(test_install PRIVATE
                             LIOD_BIN="$<TARGET_FILE:liod>"
                             LIOD_UNIT_FILE="${PROJECT_BINARY_DIR}/systemd/liod.service"
                             LIOD_BUILD_DIR="${PROJECT_BINARY_DIR}"
                             LIOD_INSTALL_PREFIX="${CMAKE_INSTALL_PREFIX}"
                             LIOD_INSTALL_BINDIR="${LIOD_INSTALL_BINDIR}"
                             LIOD_INSTALL_CONFDIR="${LIOD_INSTALL_CONFDIR}")
  # cmake --install needs every installed binary built.
  get_property(liod_installed_tools GLOBAL PROPERTY LIOD_INSTALLED_TOOLS)
  add_dependencies(test_install ${liod_installed_tools})
endif()
# External IMUs (candump / Xbus logs) through liod-replay, and the daemon with an Xsens on a pty.
liod_add_test(test_external_imu SOURCES test_external_imu.cpp
              DEPS liod_dataset liod_eval liod_drivers_can liod_drivers_xsens
                   nlohmann_json::nlohmann_json
              LABELS integration drivers TIMEOUT 300)
target_compile_definitions(test_external_imu PRIVATE
                           LIOD_SIM_BIN="$<TARGET_FILE:liod-sim>"
                           LIOD_REPLAY_BIN="$<TARGET_FILE:liod-replay>")
add_dependencies(test_external_imu liod-sim liod-replay)
if(TARGET liod)
  target_compile_definitions(test_external_imu PRIVATE LIOD_BIN="$<TARGET_FILE:liod>")
  add_dependencies(test_external_imu liod)
endif()
if(TARGET liod_app)
  target_link_libraries(test_external_imu PRIVATE liod_app)
  target_include_directories(test_external_imu PRIVATE ${PROJECT_SOURCE_DIR}/src/app)
  target_compile_definitions(test_external_imu PRIVATE LIOD_HAVE_APP)
endif()
# liod-udp-replay as a process: a real capture sent to live ports, received byte for byte.
liod_add_test(test_liod_udp_replay SOURCES test_liod_udp_replay.cpp DEPS liod_drivers_io
              LABELS integration drivers)
target_compile_definitions(test_liod_udp_replay PRIVATE
                           LIOD_UDP_REPLAY_BIN="$<TARGET_FILE:liod-udp-replay>")
add_dependencies(test_liod_udp_replay liod-udp-replay)
# The published covariance against the true error on simulated drives (NEES).
liod_add_test(test_covariance_consistency SOURCES test_covariance_consistency.cpp
              DEPS liod_core liod_sim liod_publish LABELS integration core TIMEOUT 300)
# liod-config import and the daemon's checks on FAST-LIO2 configuration files.
if(TARGET liod AND TARGET liod-config)
  liod_add_test(test_liod_config_tool SOURCES test_liod_config_tool.cpp
                LABELS integration config TIMEOUT 120)
  target_compile_definitions(test_liod_config_tool PRIVATE LIOD_BIN="$<TARGET_FILE:liod>"
                             LIOD_CONFIG_BIN="$<TARGET_FILE:liod-config>")
  add_dependencies(test_liod_config_tool liod liod-config)
endif()
# The daemon under liod.service's system-call filter (seccomp_exec loads it as systemd would).
if(TARGET liod)
  pkg_check_modules(LIBSECCOMP IMPORTED_TARGET libseccomp)
  if(LIBSECCOMP_FOUND)
    add_executable(seccomp_exec seccomp_exec.cpp)
    target_link_libraries(seccomp_exec PRIVATE PkgConfig::LIBSECCOMP)
    liod_configure_target(seccomp_exec)
    liod_add_test(test_unit_seccomp SOURCES test_unit_seccomp.cpp
                  LABELS integration daemon TIMEOUT 300)
    target_compile_definitions(test_unit_seccomp PRIVATE
                               LIOD_SECCOMP_EXEC="$<TARGET_FILE:seccomp_exec>"
                               LIOD_UNIT_FILE="${PROJECT_BINARY_DIR}/systemd/liod.service"
                               LIOD_SIM_BIN="$<TARGET_FILE:liod-sim>"
                               LIOD_UDP_REPLAY_BIN="$<TARGET_FILE:liod-udp-replay>"
                               LIOD_BIN="$<TARGET_FILE:liod>")
    add_dependencies(test_unit_seccomp seccomp_exec liod liod-sim liod-udp-replay)
  else()
    message(WARNING "libseccomp not found (tools/install-deps installs libseccomp-dev): "
                    "test_unit_seccomp is not built")
  endif()
endif()
# liod-sim's recording faults: lost packets in the point clouds and the pcap, IMU dropouts and
# host delays in every IMU output, the extrinsic hint, bad values.
liod_add_test(test_sim_faults SOURCES test_sim_faults.cpp
              DEPS liod_dataset liod_drivers_io liod_drivers_can liod_drivers_sensor
                   nlohmann_json::nlohmann_json
              LABELS integration sim faults TIMEOUT 300)
target_compile_definitions(test_sim_faults PRIVATE LIOD_SIM_BIN="$<TARGET_FILE:liod-sim>"
                           LIOD_REPLAY_BIN="$<TARGET_FILE:liod-replay>")
add_dependencies(test_sim_faults liod-sim liod-replay)
# IMU failures (dropouts, clipping) on LiveOdometry: LiDAR-only fallback and return.
liod_add_test(test_imu_fallback SOURCES test_imu_fallback.cpp DEPS liod_core liod_sim liod_eval
              LABELS integration core TIMEOUT 300)
# Moving objects (test-only agents ray-cast into a simulated street drive): pose and map.
liod_add_test(test_dynamic_objects SOURCES test_dynamic_objects.cpp DEPS liod_core liod_sim
              liod_eval LABELS integration core TIMEOUT 300)
# The LiDAR-IMU time offset estimated online: a VLP-16 walk with a J1939 IMU 15 ms late, packet
# loss and an outage, against the recording's truth and the clean run.
liod_add_test(test_time_offset SOURCES test_time_offset.cpp
              DEPS liod_dataset liod_eval nlohmann_json::nlohmann_json
              LABELS integration core TIMEOUT 240)
target_compile_definitions(test_time_offset PRIVATE LIOD_SIM_BIN="$<TARGET_FILE:liod-sim>"
                           LIOD_REPLAY_BIN="$<TARGET_FILE:liod-replay>")
add_dependencies(test_time_offset liod-sim liod-replay)

# tools/messy-world (the README's messy-world table): its counter and one whole row.
liod_add_test(test_messy_world SOURCES test_messy_world.cpp
              DEPS nlohmann_json::nlohmann_json LABELS integration core TIMEOUT 300)
target_compile_definitions(test_messy_world PRIVATE LIOD_SIM_BIN="$<TARGET_FILE:liod-sim>")
add_dependencies(test_messy_world liod-sim liod-replay liod-eval)

# tools/callgrind-scan (instructions per scan, issue 16).
liod_add_test(test_callgrind_scan SOURCES test_callgrind_scan.cpp
              DEPS nlohmann_json::nlohmann_json LABELS integration core TIMEOUT 300)
target_compile_definitions(test_callgrind_scan PRIVATE LIOD_SIM_BIN="$<TARGET_FILE:liod-sim>")
add_dependencies(test_callgrind_scan liod-sim liod-replay)

# tools/latency (the daemon's latency, issue 16): its load option and a short drive under load.
if(TARGET liod AND TARGET liod-echo)
  liod_add_test(test_latency_tool SOURCES test_latency_tool.cpp
                LABELS integration daemon TIMEOUT 300)
  target_compile_definitions(test_latency_tool PRIVATE LIOD_SIM_BIN="$<TARGET_FILE:liod-sim>")
  add_dependencies(test_latency_tool liod-sim liod liod-echo liod-udp-replay)
endif()
# Localisation on a prior map through LiveOdometry (issue 17): relocalisation from 10 m and any
# yaw, no fix on a map of another place, a kidnapping, a pose request.
liod_add_test(test_map_localization SOURCES test_map_localization.cpp DEPS liod_core liod_sim
              liod_eval liod_setup liod_dataset LABELS integration core TIMEOUT 300)
# liod-sim --bag (issue 18): its MCAP and rosbag2 sqlite3 output against the recording directory.
liod_add_test(test_liod_sim_bag SOURCES test_liod_sim_bag.cpp
              DEPS liod_bag liod_dataset LABELS integration sim bag TIMEOUT 120)
target_compile_definitions(test_liod_sim_bag PRIVATE LIOD_SIM_BIN="$<TARGET_FILE:liod-sim>")
add_dependencies(test_liod_sim_bag liod-sim)
# liod-replay on a ROS 1 bag written from a liod-sim recording (issue 18).
liod_add_test(test_bag_replay SOURCES test_bag_replay.cpp
              DEPS liod_dataset nlohmann_json::nlohmann_json bz2 lz4 LABELS integration bag
              TIMEOUT 120)
target_compile_definitions(test_bag_replay PRIVATE LIOD_SIM_BIN="$<TARGET_FILE:liod-sim>"
                                                   LIOD_REPLAY_BIN="$<TARGET_FILE:liod-replay>")
add_dependencies(test_bag_replay liod-sim liod-replay)
