#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "integration/process_helpers.hpp"
#include "liod/drivers/io/pcap_reader.hpp"
#include "liod/drivers/io/pcap_writer.hpp"
#include "liod/drivers/io/udp_receiver.hpp"
#include "liod/drivers/io/udp_replayer.hpp"

namespace {

using liod::drivers::io::IpAddress;
using liod::drivers::io::UdpDatagram;
using liod::drivers::io::UdpReceiver;
using liod::drivers::io::UdpReceiverOptions;
using ByteVec = std::vector<std::uint8_t>;

liod::StampNs realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<liod::StampNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

/// A plain UDP sender bound to `address` (port chosen by the kernel).
class Sender {
 public:
  explicit Sender(const char* address = "127.0.0.1") : fd_(socket(AF_INET, SOCK_DGRAM, 0)) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    inet_pton(AF_INET, address, &a.sin_addr);
    EXPECT_EQ(bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0) << std::strerror(errno);
    socklen_t len = sizeof(a);
    getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
  }
  Sender(const Sender&) = delete;
  Sender& operator=(const Sender&) = delete;
  ~Sender() { close(fd_); }

  void send(std::uint16_t port, const ByteVec& payload, const char* to = "127.0.0.1") const {
    sockaddr_in t{};
    t.sin_family = AF_INET;
    t.sin_port = htons(port);
    inet_pton(AF_INET, to, &t.sin_addr);
    const ssize_t n = sendto(fd_, payload.data(), payload.size(), 0,
                             reinterpret_cast<const sockaddr*>(&t), sizeof(t));
    EXPECT_EQ(n, static_cast<ssize_t>(payload.size())) << std::strerror(errno);
  }
  [[nodiscard]] std::uint16_t port() const { return port_; }

 private:
  int fd_;
  std::uint16_t port_ = 0;
};

ByteVec numbered(std::uint32_t seq, std::size_t size) {
  ByteVec p(size, static_cast<std::uint8_t>(seq * 31));
  std::memcpy(p.data(), &seq, sizeof(seq));
  return p;
}

std::uint32_t seq_of(const UdpDatagram& d) {
  std::uint32_t seq = 0;
  std::memcpy(&seq, d.payload.data(), sizeof(seq));
  return seq;
}

UdpReceiver open_loopback(UdpReceiverOptions options = {}) {
  options.bind_address = "127.0.0.1";
  options.port = 0;
  auto r = UdpReceiver::open(options);
  EXPECT_TRUE(r.has_value()) << r.error();
  return std::move(*r);
}

void expect_balanced(const liod::drivers::io::UdpReceiverCounters& c) {
  EXPECT_EQ(c.received, c.accepted + c.filtered_source + c.truncated);
}

TEST(UdpReceiver, BatchesStampsAndOrder) {
  UdpReceiverOptions options;
  options.batch_size = 16;
  UdpReceiver receiver = open_loopback(options);
  ASSERT_NE(receiver.bound_port(), 0);
  const Sender sender;
  constexpr std::uint32_t kCount = 40;
  const liod::StampNs before_ns = realtime_ns();
  // Loopback delivery completes inside sendto, so every datagram is queued when it returns.
  for (std::uint32_t i = 0; i < kCount; ++i) sender.send(receiver.bound_port(), numbered(i, 1206));
  const liod::StampNs after_ns = realtime_ns();

  std::vector<std::size_t> batch_sizes;
  std::vector<liod::StampNs> stamps;
  std::uint32_t expected_seq = 0;
  while (true) {
    auto batch = receiver.receive(0);
    ASSERT_TRUE(batch.has_value()) << batch.error();
    if (batch->empty()) break;
    batch_sizes.push_back(batch->size());
    for (const UdpDatagram& d : *batch) {
      ASSERT_EQ(d.payload.size(), 1206u);
      EXPECT_EQ(seq_of(d), expected_seq++);
      EXPECT_EQ(d.source, IpAddress::v4(127, 0, 0, 1));
      EXPECT_EQ(d.source_port, sender.port());
      EXPECT_EQ(d.destination, IpAddress::v4(127, 0, 0, 1));
      EXPECT_EQ(d.destination_port, receiver.bound_port());
      stamps.push_back(d.capture_ns);
    }
  }
  EXPECT_EQ(batch_sizes, (std::vector<std::size_t>{16, 16, 8}));
  ASSERT_EQ(stamps.size(), kCount);
  // The kernel stamps a datagram with its own reading of the real-time clock, the test reads it
  // through the vDSO: on a virtual machine the two were seen 130 us apart (a stamp after the
  // time read once every send had returned). They must agree to within 5 ms, and stay ordered.
  constexpr liod::StampNs kClockReadingsApartNs = 5'000'000;
  for (std::size_t i = 0; i < stamps.size(); ++i) {
    EXPECT_GE(stamps[i], before_ns - kClockReadingsApartNs);
    EXPECT_LE(stamps[i], after_ns + kClockReadingsApartNs);
    if (i > 0) {
      EXPECT_GE(stamps[i], stamps[i - 1]);
    }
  }
  const auto& c = receiver.counters();
  EXPECT_EQ(c.received, kCount);
  EXPECT_EQ(c.accepted, kCount);
  EXPECT_EQ(c.batches, 3u);
  EXPECT_EQ(c.missing_timestamps, 0u);
  EXPECT_EQ(c.kernel_drops, 0u);
  expect_balanced(c);
}

TEST(UdpReceiver, TimeoutReturnsAnEmptyBatch) {
  UdpReceiver receiver = open_loopback();
  auto batch = receiver.receive(20);
  ASSERT_TRUE(batch.has_value());
  EXPECT_TRUE(batch->empty());
  EXPECT_EQ(receiver.counters().received, 0u);
}

TEST(UdpReceiver, SourceFilterAcceptsOnlyTheSensor) {
  UdpReceiverOptions options;
  options.source = IpAddress::v4(127, 0, 0, 2);
  UdpReceiver receiver = open_loopback(options);
  const Sender sensor("127.0.0.2");
  const Sender other("127.0.0.3");
  const Sender same_host_other("127.0.0.1");
  for (std::uint32_t i = 0; i < 6; ++i) {
    sensor.send(receiver.bound_port(), numbered(i, 64));
    other.send(receiver.bound_port(), numbered(100 + i, 64));
    same_host_other.send(receiver.bound_port(), numbered(200 + i, 64));
  }
  std::vector<std::uint32_t> seqs;
  // A batch may be empty when all of it was filtered, so drain until all 18 were read.
  for (int round = 0; round < 100 && receiver.counters().received < 18; ++round) {
    auto batch = receiver.receive(0);
    ASSERT_TRUE(batch.has_value());
    for (const UdpDatagram& d : *batch) {
      EXPECT_EQ(d.source, IpAddress::v4(127, 0, 0, 2));
      seqs.push_back(seq_of(d));
    }
  }
  EXPECT_EQ(seqs, (std::vector<std::uint32_t>{0, 1, 2, 3, 4, 5}));
  EXPECT_EQ(receiver.counters().accepted, 6u);
  EXPECT_EQ(receiver.counters().filtered_source, 12u);
  expect_balanced(receiver.counters());

  // A source port as well: only one of two sockets on the sensor's address.
  const Sender sensor_b("127.0.0.2");
  UdpReceiverOptions by_port;
  by_port.source = IpAddress::v4(127, 0, 0, 2);
  by_port.source_port = sensor.port();
  UdpReceiver port_receiver = open_loopback(by_port);
  sensor.send(port_receiver.bound_port(), numbered(1, 8));
  sensor_b.send(port_receiver.bound_port(), numbered(2, 8));
  auto batch = port_receiver.receive(0);
  ASSERT_TRUE(batch.has_value());
  ASSERT_EQ(batch->size(), 1u);
  EXPECT_EQ(seq_of((*batch)[0]), 1u);
  EXPECT_EQ(port_receiver.counters().filtered_source, 1u);
}

TEST(UdpReceiver, TruncatedDatagramsAreCountedAndDropped) {
  UdpReceiverOptions options;
  options.max_datagram_bytes = 100;
  UdpReceiver receiver = open_loopback(options);
  const Sender sender;
  const std::vector<std::size_t> sizes = {50, 100, 101, 2000, 4, 65507};
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    sender.send(receiver.bound_port(), numbered(static_cast<std::uint32_t>(i), sizes[i]));
  }
  std::vector<std::uint32_t> seqs;
  std::vector<std::size_t> lengths;
  while (true) {
    auto batch = receiver.receive(0);
    ASSERT_TRUE(batch.has_value());
    if (batch->empty()) break;
    for (const UdpDatagram& d : *batch) {
      seqs.push_back(seq_of(d));
      lengths.push_back(d.payload.size());
    }
  }
  EXPECT_EQ(seqs, (std::vector<std::uint32_t>{0, 1, 4}));
  EXPECT_EQ(lengths, (std::vector<std::size_t>{50, 100, 4}));
  EXPECT_EQ(receiver.counters().truncated, 3u);
  expect_balanced(receiver.counters());
}

TEST(UdpReceiver, KernelDropsAreReported) {
  UdpReceiverOptions options;
  options.receive_buffer_bytes = 1;  // the kernel's minimum: a few datagrams at most
  UdpReceiver receiver = open_loopback(options);
  EXPECT_EQ(receiver.receive_buffer_requested_bytes(), 1);
  const Sender sender;
  constexpr std::uint32_t kFlood = 200;
  for (std::uint32_t i = 0; i < kFlood; ++i) sender.send(receiver.bound_port(), numbered(i, 1000));
  std::uint64_t got = 0;
  while (true) {
    auto batch = receiver.receive(0);
    ASSERT_TRUE(batch.has_value());
    if (batch->empty()) break;
    got += batch->size();
  }
  // The drop count travels with the next queued datagram, so one more reports the flood's drops.
  sender.send(receiver.bound_port(), numbered(kFlood, 1000));
  auto last = receiver.receive(0);
  ASSERT_TRUE(last.has_value());
  ASSERT_EQ(last->size(), 1u);
  EXPECT_EQ(seq_of((*last)[0]), kFlood);
  ++got;
  EXPECT_LT(got, kFlood);
  EXPECT_GT(receiver.counters().kernel_drops, 0u);
  EXPECT_EQ(got + receiver.counters().kernel_drops, kFlood + 1u);
}

TEST(UdpReceiver, LargeBufferRequestedAndGranted) {
  UdpReceiverOptions options;
  options.receive_buffer_bytes = 8 * 1024 * 1024;
  UdpReceiver receiver = open_loopback(options);
  EXPECT_EQ(receiver.receive_buffer_requested_bytes(), 8 * 1024 * 1024);
  if (geteuid() == 0) {
    // SO_RCVBUFFORCE: the request is honoured (and doubled for bookkeeping, socket(7)).
    EXPECT_GE(receiver.receive_buffer_granted_bytes(), 8 * 1024 * 1024);
  } else {
    EXPECT_GT(receiver.receive_buffer_granted_bytes(), 0);
  }
}

TEST(UdpReceiver, ReplayedRecordingArrivesIntact) {
  // A recording written by PcapWriter (with a fragmented 128-beam-sized packet), replayed to the
  // receiver by the UdpReplayer without pacing.
  // Per process: the test binary may run in several builds (and checkouts) at once.
  const std::string path =
      testing::TempDir() + "/udp_receiver_replay_" + std::to_string(::getpid()) + ".pcap";
  std::vector<ByteVec> payloads;
  for (std::uint32_t i = 0; i < 30; ++i) payloads.push_back(numbered(i, i % 3 == 0 ? 24832 : 1206));
  {
    auto writer = liod::drivers::io::PcapWriter::create(path);
    ASSERT_TRUE(writer.has_value()) << writer.error();
    for (std::size_t i = 0; i < payloads.size(); ++i) {
      UdpDatagram d;
      d.capture_ns = 1'000'000'000 + static_cast<liod::StampNs>(i) * 1'000'000;
      d.source = IpAddress::v4(10, 0, 0, 2);
      d.destination = IpAddress::v4(10, 0, 0, 1);
      d.source_port = 7502;
      d.destination_port = 7502;
      d.payload = payloads[i];
      ASSERT_TRUE(writer->write(d).has_value());
    }
    ASSERT_TRUE(writer->close().has_value());
  }
  UdpReceiverOptions options;
  options.batch_size = 8;
  options.source = IpAddress::v4(127, 0, 0, 1);
  UdpReceiver receiver = open_loopback(options);
  auto reader = liod::drivers::io::PcapReader::open(path);
  std::remove(path.c_str());  // the reader keeps it open
  ASSERT_TRUE(reader.has_value()) << reader.error();
  liod::drivers::io::ReplayOptions replay;
  replay.port = receiver.bound_port();
  replay.speed = 0.0;
  auto stats = liod::drivers::io::replay_udp(*reader, replay);
  ASSERT_TRUE(stats.has_value()) << stats.error();
  EXPECT_EQ(stats->datagrams_sent, payloads.size());
  std::size_t i = 0;
  while (true) {
    auto batch = receiver.receive(0);
    ASSERT_TRUE(batch.has_value());
    if (batch->empty()) break;
    for (const UdpDatagram& d : *batch) {
      ASSERT_LT(i, payloads.size());
      EXPECT_EQ(ByteVec(d.payload.begin(), d.payload.end()), payloads[i]) << i;
      ++i;
    }
  }
  EXPECT_EQ(i, payloads.size());
  EXPECT_EQ(receiver.counters().kernel_drops, 0u);
}

TEST(UdpReceiver, RunStopsOnTheFlag) {
  UdpReceiver receiver = open_loopback();
  const Sender sender;
  for (std::uint32_t i = 0; i < 5; ++i) sender.send(receiver.bound_port(), numbered(i, 32));
  std::atomic<bool> stop{false};
  std::uint32_t seen = 0;
  auto ran = receiver.run(
      [&](const UdpDatagram& d) {
        EXPECT_EQ(seq_of(d), seen);
        if (++seen == 5) stop = true;
      },
      stop, 10);
  EXPECT_TRUE(ran.has_value());
  EXPECT_EQ(seen, 5u);

  // Stopped from another thread while waiting on an idle socket.
  std::atomic<bool> stop_idle{false};
  std::atomic<bool> returned{false};
  std::thread waiter([&] {
    auto r = receiver.run([](const UdpDatagram&) {}, stop_idle, 10);
    EXPECT_TRUE(r.has_value());
    returned = true;
  });
  stop_idle = true;
  waiter.join();
  EXPECT_TRUE(returned.load());
}

TEST(UdpReceiver, OptionErrorsNameTheValue) {
  UdpReceiverOptions bad_address;
  bad_address.bind_address = "not-an-ip";
  auto a = UdpReceiver::open(bad_address);
  ASSERT_FALSE(a.has_value());
  EXPECT_NE(a.error().find("not-an-ip"), std::string::npos);

  UdpReceiverOptions bad_batch;
  bad_batch.batch_size = 0;
  EXPECT_FALSE(UdpReceiver::open(bad_batch).has_value());
  UdpReceiverOptions bad_size;
  bad_size.max_datagram_bytes = 70000;
  auto s = UdpReceiver::open(bad_size);
  ASSERT_FALSE(s.has_value());
  EXPECT_NE(s.error().find("70000"), std::string::npos);

  UdpReceiverOptions bad_group;
  bad_group.bind_address = "127.0.0.1";
  bad_group.multicast_group = "239.1.1";
  auto g = UdpReceiver::open(bad_group);
  ASSERT_FALSE(g.has_value());
  EXPECT_NE(g.error().find("239.1.1"), std::string::npos);

  // A unicast address is no group: the kernel refuses the join and the error says which.
  UdpReceiverOptions not_group;
  not_group.bind_address = "127.0.0.1";
  not_group.multicast_group = "10.1.2.3";
  auto n = UdpReceiver::open(not_group);
  ASSERT_FALSE(n.has_value());
  EXPECT_NE(n.error().find("IP_ADD_MEMBERSHIP"), std::string::npos);

  // Port taken by another receiver (exclusive by default).
  UdpReceiverOptions exclusive;
  exclusive.bind_address = "127.0.0.1";
  auto first = UdpReceiver::open(exclusive);
  ASSERT_TRUE(first.has_value());
  exclusive.port = first->bound_port();
  auto second = UdpReceiver::open(exclusive);
  ASSERT_FALSE(second.has_value());
  EXPECT_NE(second.error().find("bind()"), std::string::npos);
}

// ---- Port ownership against another user's process (the tests run as root; the other process
// is a child that drops to nobody, as an unprivileged user on the sensor computer would be).

constexpr uid_t kNobody = 65534;

/// The exit code of a child within `limit` (SIGKILL after it), or -1.
int wait_exit_code(pid_t pid, std::chrono::seconds limit) {
  const int status = liod::test_support::wait_child(pid, limit);
  if (status != -1) return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  ::kill(pid, SIGKILL);
  (void)::waitpid(pid, nullptr, 0);
  return -1;
}

/// Forks a child that becomes user nobody and returns body()'s value as its exit code.
pid_t fork_as_nobody(const std::function<int()>& body) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (::setgid(kNobody) != 0 || ::setuid(kNobody) != 0) ::_exit(100);
    ::_exit(body());
  }
  return pid;
}

/// bind's errno for a socket bound as a port hijacker would (the socket stays open in `fd`).
int bind_sharing(const char* address, std::uint16_t port, int& fd) {
  int error = 0;
  fd = liod::test_support::bind_udp_sharing(address, port, error);
  return error;
}

TEST(UdpReceiver, AnotherUserCannotBindTheOpenPort) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to start a process as another user";
  UdpReceiverOptions o;
  o.bind_address = "0.0.0.0";
  auto receiver = UdpReceiver::open(o);
  ASSERT_TRUE(receiver.has_value()) << receiver.error();
  const std::uint16_t port = receiver->bound_port();
  // Neither the same wildcard address nor a more specific one (which would win the unicast
  // datagrams) can be bound by another user while the receiver is open.
  const pid_t child = fork_as_nobody([port] {
    int fd_any = -1;
    int fd_lo = -1;
    const bool any_refused = bind_sharing("0.0.0.0", port, fd_any) == EADDRINUSE;
    const bool lo_refused = bind_sharing("127.0.0.1", port, fd_lo) == EADDRINUSE;
    return (any_refused ? 0 : 1) + (lo_refused ? 0 : 2);
  });
  ASSERT_GT(child, 0);
  EXPECT_EQ(wait_exit_code(child, std::chrono::seconds(10)), 0)
      << "1: 0.0.0.0 bound, 2: 127.0.0.1 bound, 3: both, 100: setuid failed";

  // Shared on purpose (share_port): a second socket may bind, as before.
  UdpReceiverOptions shared;
  shared.bind_address = "127.0.0.1";
  shared.share_port = true;
  auto a = UdpReceiver::open(shared);
  ASSERT_TRUE(a.has_value()) << a.error();
  shared.port = a->bound_port();
  auto b = UdpReceiver::open(shared);
  EXPECT_TRUE(b.has_value()) << b.error();
}

TEST(UdpReceiver, PortHeldByAnotherUserIsAClearError) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to start a process as another user";
  int to_parent[2];
  int to_child[2];
  ASSERT_EQ(::pipe(to_parent), 0);
  ASSERT_EQ(::pipe(to_child), 0);
  const pid_t child = fork_as_nobody([&] {
    ::close(to_child[1]);  // the parent's end: closing it there is the child's signal to end
    ::close(to_parent[0]);
    int fd = -1;
    if (bind_sharing("0.0.0.0", 0, fd) != 0) return 1;
    sockaddr_in a{};
    socklen_t len = sizeof(a);
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    const std::uint16_t port = ntohs(a.sin_port);
    if (::write(to_parent[1], &port, sizeof(port)) != sizeof(port)) return 2;
    // Holds the port until the parent is done (its end closed), at most 10 s.
    pollfd p{to_child[0], POLLIN, 0};
    (void)::poll(&p, 1, 10000);
    return 0;
  });
  ASSERT_GT(child, 0);
  ::close(to_parent[1]);
  ::close(to_child[0]);
  std::uint16_t port = 0;
  pollfd p{to_parent[0], POLLIN, 0};
  const bool got = ::poll(&p, 1, 10000) == 1 && ::read(to_parent[0], &port, sizeof(port)) == 2;
  std::string error;
  if (got) {
    UdpReceiverOptions o;
    o.bind_address = "0.0.0.0";
    o.port = port;
    auto r = UdpReceiver::open(o);
    EXPECT_FALSE(r.has_value()) << "bound a port another user holds";
    if (!r) error = r.error();
  }
  ::close(to_child[1]);
  ::close(to_parent[0]);
  EXPECT_EQ(wait_exit_code(child, std::chrono::seconds(10)), 0);
  ASSERT_TRUE(got) << "the child did not report its port";
  const std::string p_text = std::to_string(port);
  EXPECT_NE(error.find("Address already in use"), std::string::npos) << error;
  EXPECT_NE(error.find("another process holds UDP port " + p_text), std::string::npos) << error;
  EXPECT_NE(error.find("ss -ulpn sport = :" + p_text), std::string::npos) << error;
}

}  // namespace

TEST(UdpReceiver, ReplayOnACommonTimeBaseKeepsItsOffsetFromTheOrigin) {
  // One of several streams replayed side by side (liod-udp-replay): its first datagram was
  // captured 150 ms after the common origin, so it is sent no earlier than 150 ms after the
  // common start (sleep_until never returns early); the recorded span is its own.
  const std::string path =
      testing::TempDir() + "/udp_receiver_origin_" + std::to_string(::getpid()) + ".pcap";
  constexpr liod::StampNs kFirstNs = 1'000'000'000;
  {
    auto writer = liod::drivers::io::PcapWriter::create(path);
    ASSERT_TRUE(writer.has_value()) << writer.error();
    for (std::uint32_t i = 0; i < 3; ++i) {
      UdpDatagram d;
      d.capture_ns = kFirstNs + static_cast<liod::StampNs>(i) * 1'000'000;
      d.source = IpAddress::v4(10, 0, 0, 2);
      d.destination = IpAddress::v4(10, 0, 0, 1);
      d.source_port = 7503;
      d.destination_port = 7503;
      const ByteVec payload = numbered(i, 48);
      d.payload = payload;
      ASSERT_TRUE(writer->write(d).has_value());
    }
    ASSERT_TRUE(writer->close().has_value());
  }
  UdpReceiver receiver = open_loopback({});
  auto reader = liod::drivers::io::PcapReader::open(path);
  std::remove(path.c_str());
  ASSERT_TRUE(reader.has_value()) << reader.error();
  liod::drivers::io::ReplayOptions replay;
  replay.port = receiver.bound_port();
  replay.origin_ns = kFirstNs - 150'000'000;
  const auto start = std::chrono::steady_clock::now();
  replay.start = start;
  auto stats = liod::drivers::io::replay_udp(*reader, replay);
  const auto took = std::chrono::steady_clock::now() - start;
  ASSERT_TRUE(stats.has_value()) << stats.error();
  EXPECT_EQ(stats->datagrams_sent, 3u);
  EXPECT_EQ(stats->recorded_span_ns, 2'000'000);
  EXPECT_GE(took, std::chrono::milliseconds(152));
  EXPECT_GE(stats->wall_ns, 152'000'000);
}
