// Runs as a statically linked program inside the QEMU guest (tools/can-guest), after /init has
// loaded can, can-raw, can-dev, vcan and brought up vcan0. A peer thread writes J1939 ARI/ACCS,
// Xsens CAN groups, frames the kernel filter must reject, and error frames onto vcan0 through a
// raw socket; the production CanSocket receives them with kernel filters and time stamps, and the
// production CanImuAssembler decodes them. The verdict is one line on the console:
// "LIOD-CAN-GUEST: PASS ..." or "LIOD-CAN-GUEST: FAIL <reason>"; the exit code matches.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <numbers>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "liod/drivers/can/candump.hpp"
#include "liod/drivers/can/imu_assembler.hpp"
#include "liod/drivers/can/socketcan.hpp"

namespace can = liod::drivers::can;

namespace {

constexpr const char* kInterface = "vcan0";
constexpr int kSamples = 400;                 // per protocol
constexpr std::uint8_t kImuAddress = 0x80;    // J1939 sender under test
constexpr std::uint8_t kOtherAddress = 0x81;  // same PGNs, another sender: filtered out
constexpr std::uint32_t kEndId = 0x7F0;       // end-of-test marker (standard id)
constexpr std::uint32_t kNoiseStandardId = 0x123;
constexpr std::uint32_t kNoisePgn = 65265;            // CCVS, not an IMU PGN
constexpr std::uint32_t kTickStart = 4'000'000'000u;  // near the u32 wrap of SampleTime
constexpr std::uint32_t kTicksPerSample = 25;         // 400 Hz in 10 kHz ticks
constexpr int kClipEvery = 37;  // every 37th Xsens group reports gyro clipping
constexpr int kReceiveBufferBytes = 4 << 20;
constexpr std::chrono::milliseconds kPollTimeout{2000};
constexpr double kRadPerDeg = std::numbers::pi / 180.0;

struct Sent {
  std::array<double, 3> rate_dps{};  // J1939: pitch, roll, yaw
  std::array<double, 3> accel_mps2{};
  std::array<double, 3> xs_gyro_radps{};
  std::array<double, 3> xs_accel_mps2{};
  std::uint32_t ticks = 0;
  std::uint16_t counter = 0;
  bool clip = false;
};

std::vector<Sent> make_plan() {
  std::mt19937 rng(5005);
  std::normal_distribution<double> rate(0.0, 40.0);
  std::normal_distribution<double> acc(0.0, 4.0);
  std::normal_distribution<double> gyro(0.0, 2.0);
  std::vector<Sent> plan(kSamples);
  for (int i = 0; i < kSamples; ++i) {
    Sent& s = plan[static_cast<std::size_t>(i)];
    s.rate_dps = {rate(rng), rate(rng), rate(rng)};
    s.accel_mps2 = {acc(rng), acc(rng), 9.81 + acc(rng)};
    s.xs_gyro_radps = {gyro(rng), gyro(rng), gyro(rng)};
    s.xs_accel_mps2 = {acc(rng), acc(rng), -9.81 + acc(rng)};
    s.ticks = kTickStart + static_cast<std::uint32_t>(i) * kTicksPerSample;
    s.counter = static_cast<std::uint16_t>(65500 + i);  // wraps through 0
    s.clip = i % kClipEvery == 0;
  }
  return plan;
}

can::CanFrame j1939_frame(std::uint8_t priority, std::uint32_t pgn, std::uint8_t sa) {
  can::CanFrame f;
  f.extended = true;
  f.dlc = 8;
  f.id = can::encode_j1939_id({priority, pgn, sa, can::kJ1939GlobalAddress}).value_or(0);
  return f;
}

can::CanFrame xsens_frame(can::XsensCanKind kind, const std::array<double, 3>& v,
                          std::uint32_t integer) {
  can::XsensCanMessage m;
  m.kind = kind;
  m.values = {v[0], v[1], v[2], 0.0};
  m.integer = integer;
  can::CanFrame f;
  can::encode_xsens_can(m, can::XsensCanIds{}, f);
  return f;
}

// The peer: its own raw socket (the production send path), frames in a fixed order.
std::string run_peer(const std::vector<Sent>& plan) {
  can::CanSocketOptions opt;
  opt.interface = kInterface;
  opt.error_frames = false;
  opt.filters = {can::exact_filter(0, false)};  // receives (almost) nothing
  auto sock = can::CanSocket::open(opt);
  if (!sock) return "peer: " + sock.error();
  std::string failure;
  const auto send = [&](const can::CanFrame& f) {
    while (failure.empty()) {
      const auto r = sock->send(f);
      if (!r) {
        failure = "peer: " + r.error();
      } else if (*r) {
        return;
      } else {
        std::this_thread::yield();  // queue full: let the receiver run
      }
    }
  };
  for (const Sent& s : plan) {
    can::J1939AngularRate ari;
    ari.rate_dps = s.rate_dps;
    can::CanFrame fr = j1939_frame(3, can::kPgnAngularRate, kImuAddress);
    can::encode_angular_rate(ari, std::span<std::uint8_t, 8>(fr.data));
    send(fr);
    can::CanFrame other = j1939_frame(3, can::kPgnAngularRate, kOtherAddress);
    other.data = fr.data;
    send(other);
    can::J1939Acceleration accs;
    accs.accel_mps2 = s.accel_mps2;
    can::CanFrame fa = j1939_frame(2, can::kPgnAcceleration, kImuAddress);
    can::encode_acceleration(accs, std::span<std::uint8_t, 8>(fa.data));
    send(fa);
    send(j1939_frame(6, kNoisePgn, kImuAddress));
    send(xsens_frame(can::XsensCanKind::kSampleTime, {}, s.ticks));
    send(xsens_frame(can::XsensCanKind::kGroupCounter, {}, s.counter));
    send(xsens_frame(can::XsensCanKind::kStatusWord, {}, s.clip ? 1u << 11 : 0u));
    can::CanFrame noise;
    noise.id = kNoiseStandardId;
    noise.dlc = 2;
    send(noise);
    send(xsens_frame(can::XsensCanKind::kRateOfTurn, s.xs_gyro_radps, 0));
    send(xsens_frame(can::XsensCanKind::kAcceleration, s.xs_accel_mps2, 0));
  }
  for (const can::CanBusState st :
       {can::CanBusState::kErrorWarning, can::CanBusState::kErrorPassive, can::CanBusState::kBusOff,
        can::CanBusState::kErrorActive}) {
    send(can::make_error_frame(st, st == can::CanBusState::kBusOff ? 255 : 100, 7));
  }
  // A remote request on a filtered identifier: CAN_RAW_FILTER as set up by CanSocket admits data
  // frames only.
  can::CanFrame rtr;
  rtr.id = can::XsensCanIds{}.id_of(can::XsensCanKind::kRateOfTurn);
  rtr.remote = true;
  rtr.dlc = 6;
  send(rtr);
  can::CanFrame end;
  end.id = kEndId;
  end.dlc = 1;
  end.data[0] = 0xE5;
  send(end);
  return failure;
}

bool near(double a, double b, double tol) {
  return std::abs(a - b) <= tol;
}

int fail(const std::string& why) {
  std::printf("LIOD-CAN-GUEST: FAIL %s\n", why.c_str());
  std::fflush(stdout);
  return 1;
}

liod::StampNs realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return ts.tv_sec * liod::kNsPerSecond + ts.tv_nsec;
}

double uptime_s() {
  timespec ts{};
  clock_gettime(CLOCK_BOOTTIME, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

}  // namespace

int main() {
  std::printf("LIOD-CAN-GUEST: probe started at %.3f s after boot\n", uptime_s());
  const std::vector<Sent> plan = make_plan();
  const can::XsensCanIds xs;

  can::CanSocketOptions opt;
  opt.interface = kInterface;
  opt.receive_buffer_bytes = kReceiveBufferBytes;
  opt.filters = {can::j1939_pgn_filter(can::kPgnAngularRate, kImuAddress),
                 can::j1939_pgn_filter(can::kPgnAcceleration, kImuAddress),
                 can::exact_filter(xs.id_of(can::XsensCanKind::kSampleTime), false),
                 can::exact_filter(xs.id_of(can::XsensCanKind::kGroupCounter), false),
                 can::exact_filter(xs.id_of(can::XsensCanKind::kStatusWord), false),
                 can::exact_filter(xs.id_of(can::XsensCanKind::kRateOfTurn), false),
                 can::exact_filter(xs.id_of(can::XsensCanKind::kAcceleration), false),
                 can::exact_filter(kEndId, false)};
  auto rx = can::CanSocket::open(opt);
  if (!rx) return fail(rx.error());
  // A second receiver without identifier filters sees the whole bus: proves the rejected frames
  // were really sent, so their absence on `rx` is the kernel filter's doing.
  can::CanSocketOptions all_opt;
  all_opt.interface = kInterface;
  all_opt.receive_buffer_bytes = kReceiveBufferBytes;
  all_opt.error_frames = false;
  auto all = can::CanSocket::open(all_opt);
  if (!all) return fail(all.error());

  const liod::StampNs start_ns = realtime_ns();
  const double t0 = uptime_s();
  std::string peer_failure;
  std::thread peer([&] { peer_failure = run_peer(plan); });

  // The peer thread can be preempted inside a group under TCG; a generous window keeps such a
  // pause from splitting pairs (the order of the frames, not the window, pairs them here).
  constexpr liod::StampNs kPairWindowNs = 200'000'000;
  can::CanImuAssemblerConfig jcfg;
  jcfg.j1939_source_address = kImuAddress;
  jcfg.max_pair_gap_ns = kPairWindowNs;
  can::CanImuAssembler j1939(jcfg);
  can::CanImuAssemblerConfig xcfg;
  xcfg.protocol = can::CanImuProtocol::kXsens;
  xcfg.max_pair_gap_ns = kPairWindowNs;
  can::CanImuAssembler xsens(xcfg);

  std::string problem;
  std::size_t j_index = 0;
  std::size_t x_index = 0;
  liod::StampNs last_ns = 0;
  liod::StampNs first_ns = 0;
  std::uint64_t frames = 0;
  std::uint64_t rejected_seen = 0;
  std::vector<can::CanBusState> states;
  std::vector<can::CanFrame> received;
  received.reserve(static_cast<std::size_t>(kSamples) * 8);
  constexpr double kRateTol = 0.5 / 128.0 * kRadPerDeg + 1e-12;
  constexpr double kAccTol = 0.005 + 1e-9;
  bool ended = false;
  while (!ended && problem.empty()) {
    can::CanFrame f;
    const auto r = rx->receive(f, kPollTimeout);
    if (!r) {
      problem = r.error();
      break;
    }
    if (!*r) {
      problem = "no frame within 2 s after " + std::to_string(frames) + " frames";
      break;
    }
    ++frames;
    if (f.stamp_ns == 0) {
      problem = "frame without kernel time stamp";
      break;
    }
    if (f.stamp_ns < last_ns || f.stamp_ns < start_ns || f.stamp_ns > realtime_ns()) {
      problem = "kernel time stamps not monotonic";
      break;
    }
    if (first_ns == 0) first_ns = f.stamp_ns;
    last_ns = f.stamp_ns;
    received.push_back(f);
    if (f.error) {
      states.push_back(rx->bus_state());
      continue;
    }
    if (f.remote) {
      problem = "kernel filter let a remote frame through";
      break;
    }
    if (!f.extended && f.id == kEndId) {
      ended = true;
      break;
    }
    const bool should_be_filtered =
        (!f.extended && f.id == kNoiseStandardId) ||
        (f.extended && (can::decode_j1939_id(f.id).source_address != kImuAddress ||
                        can::decode_j1939_id(f.id).pgn == kNoisePgn));
    if (should_be_filtered) ++rejected_seen;
    if (auto s = j1939.push(f)) {
      if (j_index >= plan.size()) {
        problem = "more J1939 samples than sent";
        break;
      }
      const Sent& e = plan[j_index++];
      for (int k = 0; k < 3; ++k) {
        const auto kk = static_cast<std::size_t>(k);
        if (!near(s->imu.gyro_radps[k], e.rate_dps[kk] * kRadPerDeg, kRateTol) ||
            !near(s->imu.accel_mps2[k], e.accel_mps2[kk], kAccTol)) {
          problem = "J1939 sample " + std::to_string(j_index - 1) + " differs from what was sent";
        }
      }
      if (s->source_address != kImuAddress) problem = "J1939 sample from the wrong source address";
    }
    if (auto s = xsens.push(f)) {
      if (x_index >= plan.size()) {
        problem = "more Xsens samples than sent";
        break;
      }
      const Sent& e = plan[x_index++];
      for (int k = 0; k < 3; ++k) {
        const auto kk = static_cast<std::size_t>(k);
        if (!near(s->imu.gyro_radps[k], e.xs_gyro_radps[kk], 0.5 / 512.0 + 1e-12) ||
            !near(s->imu.accel_mps2[k], e.xs_accel_mps2[kk], 0.5 / 256.0 + 1e-12)) {
          problem = "Xsens sample " + std::to_string(x_index - 1) + " differs from what was sent";
        }
      }
      if (s->device_ticks_10khz != e.ticks || s->group_counter != e.counter ||
          s->imu.saturated != e.clip) {
        problem = "Xsens sample " + std::to_string(x_index - 1) + " has wrong ticks/counter/clip";
      }
    }
  }
  peer.join();
  const double elapsed_s = uptime_s() - t0;
  if (!peer_failure.empty()) return fail(peer_failure);
  if (!problem.empty()) return fail(problem);

  // The unfiltered socket: everything the peer sent except error frames.
  std::uint64_t all_frames = 0;
  while (true) {
    can::CanFrame f;
    const auto r = all->receive(f, std::chrono::milliseconds(0));
    if (!r) return fail(r.error());
    if (!*r) break;
    ++all_frames;
  }
  const std::uint64_t expected_all = static_cast<std::uint64_t>(kSamples) * 10 + 2;
  const std::uint64_t expected_rx = static_cast<std::uint64_t>(kSamples) * 7 + 4 + 1;
  const can::CanSocketCounters& c = rx->counters();
  if (all_frames != expected_all) {
    return fail("unfiltered socket got " + std::to_string(all_frames) + " frames, peer sent " +
                std::to_string(expected_all));
  }
  if (rejected_seen != 0) return fail("kernel filter let through unwanted frames");
  if (frames != expected_rx) {
    return fail("filtered socket got " + std::to_string(frames) + " frames, expected " +
                std::to_string(expected_rx));
  }
  if (c.kernel_drops != 0 || c.missing_stamps != 0) return fail("kernel drops or missing stamps");
  if (j_index != plan.size() || x_index != plan.size()) {
    return fail("samples: J1939 " + std::to_string(j_index) + ", Xsens " + std::to_string(x_index) +
                " of " + std::to_string(plan.size()));
  }
  const can::CanImuCounters& jc = j1939.counters();
  const can::CanImuCounters& xc = xsens.counters();
  if (jc.unpaired_rate + jc.unpaired_accel + xc.unpaired_rate + xc.unpaired_accel != 0) {
    return fail("unpaired messages");
  }
  const std::vector<can::CanBusState> expected_states = {
      can::CanBusState::kErrorWarning, can::CanBusState::kErrorPassive, can::CanBusState::kBusOff,
      can::CanBusState::kErrorActive};
  if (states != expected_states || c.bus_off_events != 1 || c.error_passive_events != 1 ||
      c.restarts != 1 || c.error_frames != 4) {
    return fail("error frames: got " + std::to_string(states.size()) +
                " states / counters differ from warning, passive, bus-off, restart");
  }
  // The kernel-stamped capture written as a candump log and replayed gives the same samples.
  const std::string log_path = "/tmp/capture.log";
  {
    auto w = can::CandumpWriter::create(log_path);
    if (!w) return fail(w.error());
    for (const can::CanFrame& f : received) {
      if (auto r = w->write(f, kInterface); !r) return fail(r.error());
    }
    if (auto r = w->close(); !r) return fail(r.error());
  }
  auto reader = can::CandumpReader::open(log_path);
  if (!reader) return fail(reader.error());
  can::CanImuAssembler replay_j1939(jcfg);
  can::CanImuAssembler replay_xsens(xcfg);
  std::size_t replay_samples = 0;
  can::CandumpRecord rec;
  while (true) {
    const auto r = reader->next(rec);
    if (!r) return fail(r.error());
    if (!*r) break;
    if (replay_j1939.push(rec.frame)) ++replay_samples;
    if (replay_xsens.push(rec.frame)) ++replay_samples;
  }
  if (reader->counters().frames != received.size() || replay_samples != 2 * plan.size()) {
    return fail("candump replay of the capture: " + std::to_string(replay_samples) + " samples");
  }
  std::printf(
      "LIOD-CAN-GUEST: PASS frames=%llu unfiltered=%llu j1939_samples=%zu xsens_samples=%zu "
      "error_frames=%llu stamps_span_ms=%.3f receive_s=%.3f uptime_s=%.3f\n",
      static_cast<unsigned long long>(frames), static_cast<unsigned long long>(all_frames), j_index,
      x_index, static_cast<unsigned long long>(c.error_frames),
      static_cast<double>(last_ns - first_ns) * 1e-6, elapsed_s, uptime_s());
  std::fflush(stdout);
  return 0;
}
