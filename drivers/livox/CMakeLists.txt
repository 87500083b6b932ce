# Livox Mid-360 (SDK2 protocol) point-cloud and IMU packets.
liod_add_library(liod_drivers_livox
  SOURCES
    packet.cpp          # CRCs, header, point formats, IMU record
    scan_assembler.cpp  # packets -> sweeps cut by time, stream counters
    encoder.cpp         # points / IMU samples -> packets (simulator)
  DEPS liod_types)
