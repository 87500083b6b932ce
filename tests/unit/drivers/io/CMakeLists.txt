pkg_check_modules(LIBPCAP_TEST REQUIRED IMPORTED_TARGET libpcap)

liod_add_test(test_pcap_reader
  SOURCES test_pcap_reader.cpp
  DEPS liod_drivers_io PkgConfig::LIBPCAP_TEST
  LABELS unit drivers)

liod_add_test(test_udp_replayer
  SOURCES test_udp_replayer.cpp
  DEPS liod_drivers_io Threads::Threads
  LABELS unit drivers)

liod_add_test(test_pcap_writer
  SOURCES test_pcap_writer.cpp
  DEPS liod_drivers_io PkgConfig::LIBPCAP_TEST
  LABELS unit drivers)

liod_add_test(test_udp_receiver
  SOURCES test_udp_receiver.cpp
  DEPS liod_drivers_io Threads::Threads
  LABELS unit drivers)

# Multicast over a veth pair into a network namespace (skips when namespaces are not permitted).
liod_add_test(test_udp_multicast
  SOURCES test_udp_multicast.cpp
  DEPS liod_drivers_io Threads::Threads
  LABELS unit drivers net)
