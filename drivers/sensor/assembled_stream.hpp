#pragma once
/// @file assembled_stream.hpp
/// Private: the one LidarStream over a vendor's scan assembler (Hesai, Velodyne, Livox). The
/// stream does what is the same for every vendor: lidar packets into the assembler, its verdict
/// (PushStatus) counted as PushResult / DropReason, completed sweeps emitted and counted,
/// stats() as the common counters followed by the vendor's. A policy type supplies the rest.
///
/// A policy derives from AssemblerPolicy (which supplies "none" for the optional parts) and has:
///  - `using Assembler`: push(Bytes, StampNs) -> Assembler::Status (PushStatus), stats();
///  - `static DropReason reason_of(PacketStatus)`: why a malformed packet was rejected;
///  - `static constexpr std::array kStats` of StatField: the assembler's counters in stats()
///    order, with their names ("hesai.packets", ...);
///  - `void take(Assembler&, SweepEmitter&)`: emits the sweep(s) a push() completed, deciding
///    which are complete;
///  - `void flush(Assembler&, SweepEmitter&)`: emits what the assembler still holds;
///  optionally (hiding AssemblerPolicy's):
///  - `std::optional<PushResult> push_other(datagram, ports, counters, sink)`: a datagram on
///    another port (Velodyne position, Livox IMU), nullopt when none of the policy's;
///  - `void after_lidar(const Assembler&, const Assembler::Status&, Sink&)`: notices;
///  - `void append_stats(std::vector<Counter>&) const`: counters of the extra ports, last.

#include <cstdint>
#include <optional>
#include <string_view>
#include <utility>
#include <vector>

#include "streams.hpp"

namespace liod::drivers::sensor::detail {

/// One vendor counter of stats(): its name and the assembler's StreamStats field.
template <typename Stats>
struct StatField {
  std::string_view name;
  std::uint64_t Stats::*field;
};

/// The optional parts of a policy: no other ports, no notices, no extra counters.
struct AssemblerPolicy {
  std::optional<PushResult> push_other(const io::UdpDatagram& /*datagram*/,
                                       const StreamPorts& /*ports*/, CommonCounters& /*counters*/,
                                       Sink& /*sink*/) {
    return std::nullopt;
  }
  template <typename Assembler, typename Status>
  void after_lidar(const Assembler& /*assembler*/, const Status& /*status*/, Sink& /*sink*/) {}
  void append_stats(std::vector<Counter>& /*out*/) const {}
};

template <typename Policy>
class AssembledStream final : public LidarStream {
 public:
  using Assembler = typename Policy::Assembler;

  AssembledStream(const KnownModel& model, Assembler assembler, StreamPorts ports,
                  Policy policy = {})
      : model_(model),
        assembler_(std::move(assembler)),
        ports_(ports),
        policy_(std::move(policy)) {}

  [[nodiscard]] const KnownModel& model() const override { return model_; }
  [[nodiscard]] const StreamPorts& ports() const override { return ports_; }
  [[nodiscard]] const CommonCounters& counters() const override { return counters_; }

  PushResult push(const io::UdpDatagram& datagram, Sink& sink) override {
    if (datagram.destination_port == ports_.lidar) {
      const typename Assembler::Status status =
          assembler_.push(datagram.payload, datagram.capture_ns);
      if (status.sweep_ready) {
        SweepEmitter out(counters_, scan_, sink);
        policy_.take(assembler_, out);
      }
      policy_.after_lidar(assembler_, status, sink);
      return count_lidar(counters_, status, &Policy::reason_of);
    }
    if (const std::optional<PushResult> r = policy_.push_other(datagram, ports_, counters_, sink)) {
      return *r;
    }
    return count_push(counters_, PushResult::kOtherPort);
  }

  void flush(Sink& sink) override {
    SweepEmitter out(counters_, scan_, sink);
    policy_.flush(assembler_, out);
  }

  [[nodiscard]] std::vector<Counter> stats() const override {
    std::vector<Counter> out;
    append_common(counters_, out);
    const auto& s = assembler_.stats();
    for (const auto& f : Policy::kStats) out.push_back({std::string(f.name), s.*f.field});
    policy_.append_stats(out);
    return out;
  }

 private:
  const KnownModel& model_;
  Assembler assembler_;
  StreamPorts ports_;
  Policy policy_;
  LidarScan scan_;
  CommonCounters counters_;
};

}  // namespace liod::drivers::sensor::detail
