#pragma once
/// @file arrival_queue.hpp
/// The two queues of an input whose data carry receive times (a pcap's capture times, a bag's log
/// times): sweeps as decoded, IMU samples through the ImuArrivalGuard, taken out in arrival order
/// (arrival_order.hpp) with `delivered` (everything received up to then has been pushed) as both
/// streams' watermark, as the daemon takes its two rings.

#include <cstdint>
#include <deque>

#include "liod-replay/inputs.hpp"
#include "liod/core/arrival_order.hpp"
#include "liod/core/imu_arrival_guard.hpp"

namespace liod::tools {

class ArrivalQueue {
 public:
  explicit ArrivalQueue(ImuArrivalGuard guard) : guard_(std::move(guard)) {}

  void push_scan(LidarScan scan, HostRealNs received_ns) {
    InputEvent e;
    e.kind = InputEvent::Kind::kScan;
    e.scan = std::move(scan);
    e.received_ns = received_ns;
    scans_.push_back(std::move(e));
  }
  void push_imu(const ImuSample& sample, HostRealNs received_ns) {
    for (const ImuRecord& r : guard_.push(sample, received_ns)) imu_.push_back(r);
  }
  /// The next event in arrival order, or false when the input must deliver more first (or, with
  /// `ended`, when both queues are empty).
  bool pop(InputEvent& out, HostRealNs delivered, bool ended) {
    ArrivalHeads h;
    if (!imu_.empty()) h.imu = imu_.front().received_ns;
    if (!scans_.empty()) h.scan = scans_.front().received_ns;
    h.scan_watermark = ended ? INT64_MAX : delivered;
    h.imu_watermark = ended ? INT64_MAX : guard_.delivered_up_to(delivered);
    const NextInput n = next_in_arrival_order(h);
    if (n == NextInput::kImu) {
      out.kind = InputEvent::Kind::kImu;
      out.imu = imu_.front().sample;
      out.received_ns = imu_.front().received_ns;
      imu_.pop_front();
      return true;
    }
    if (n == NextInput::kScan) {
      out = std::move(scans_.front());
      scans_.pop_front();
      return true;
    }
    return false;
  }
  /// The guard's counters as the stats file gives them.
  [[nodiscard]] nlohmann::json guard_json() const {
    const ImuArrivalCounters& g = guard_.counters();
    return {{"placed", g.placed}, {"unplaced", g.unplaced}, {"rejected", g.rejected}};
  }

 private:
  ImuArrivalGuard guard_;
  std::deque<InputEvent> scans_;
  std::deque<ImuRecord> imu_;
};

}  // namespace liod::tools
