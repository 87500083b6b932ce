# CAN IMUs: J1939 ARI/ACCS and Xsens MTi-600 CAN messages (pure decoders), pairing into
# ImuSample, candump -l logs, and the SocketCAN raw socket (Linux only, no extra libraries).
liod_add_library(liod_drivers_can
  SOURCES
    can_frame.cpp      # frame type, error frames -> bus state
    j1939.cpp          # 29-bit identifiers, ARI (PGN 61482) and ACCS (PGN 61485)
    xsens_can.cpp      # Xsens CAN output messages
    imu_assembler.cpp  # rate + acceleration -> ImuSample
    imu_encoder.cpp    # ImuSample -> the frames an IMU sends (simulator, tests)
    candump.cpp        # candump -l log reader and writer
    socketcan.cpp      # raw CAN socket: filters, kernel stamps, error frames
  DEPS liod_types)
