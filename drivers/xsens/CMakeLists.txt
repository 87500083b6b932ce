# Xsens MTi driver: Xbus protocol, MTData2, device-time bookkeeping, start-up session, serial
# transport and the device loop (liod_drivers_xsens, no libusb); the libusb transport is its own
# library (liod_drivers_xsens_usb) so that users of the protocol do not link libusb.
liod_add_library(liod_drivers_xsens
  SOURCES
    xbus.cpp           # framing, checksum, streaming parser, builders, ack/error parsing
    mtdata2.cpp        # MTData2 items in every precision, encoder
    sample_stream.cpp  # SampleTimeFine unwrap, gaps, duplicates, clock jumps -> samples
    session.cpp        # GoToConfig -> SetOutputConfiguration -> GoToMeasurement state machine
    xbus_log.cpp       # ImuSample -> MTData2 byte log (simulator)
    serial_transport.cpp  # termios
    device.cpp         # transport + parser + session + stream, re-open after errors
  DEPS liod_types)

pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
liod_add_library(liod_drivers_xsens_usb
  SOURCES usb_transport.cpp  # libusb: vendor 0x2639, bulk endpoints from the descriptors
  DEPS liod_drivers_xsens
  PRIVATE_DEPS PkgConfig::LIBUSB)
