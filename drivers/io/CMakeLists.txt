# Transports: recordings (pcap/pcapng through libpcap), live UDP (Linux sockets).
pkg_check_modules(LIBPCAP REQUIRED IMPORTED_TARGET libpcap)

liod_add_library(liod_drivers_io
  SOURCES udp_datagram.cpp pcap_reader.cpp pcap_writer.cpp udp_receiver.cpp udp_replayer.cpp
  DEPS liod_types
  PRIVATE_DEPS PkgConfig::LIBPCAP)
