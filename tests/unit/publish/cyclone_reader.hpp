#pragma once
/// @file cyclone_reader.hpp
/// Test helper: a Cyclone DDS reader of one liod topic (own participant) that waits for data with a
/// waitset and a timeout, and the loopback configuration of shared/docs/TESTING.md.

#include <dds/dds.h>

#include <chrono>
#include <cstdlib>
#include <optional>
#include <string>

namespace liod::publish::testing {

/// Points CYCLONEDDS_URI at the loopback-only config; call before the first participant exists.
inline void use_loopback_config() {
  ::setenv("CYCLONEDDS_URI",
           "file://" LIOD_SOURCE_DIR "/tests/unit/publish/cyclonedds_loopback.xml", 1);
}

/// A reader of C type T (a Cyclone idlc type) on a DDS topic, reliable or best effort, volatile
/// (or transient local: it then gets what a transient-local writer wrote before it existed).
template <typename T>
class CycloneReader {
 public:
  CycloneReader(std::uint32_t domain_id, const dds_topic_descriptor_t* desc,
                const std::string& dds_topic, bool reliable = true, int depth = 1000,
                bool transient_local = false) {
    participant_ = dds_create_participant(domain_id, nullptr, nullptr);
    dds_qos_t* qos = dds_create_qos();
    dds_qset_reliability(qos, reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
                         100'000'000);
    dds_qset_durability(qos,
                        transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
    dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, depth);
    const dds_entity_t topic =
        dds_create_topic(participant_, desc, dds_topic.c_str(), nullptr, nullptr);
    reader_ = dds_create_reader(participant_, topic, qos, nullptr);
    dds_delete_qos(qos);
    waitset_ = dds_create_waitset(participant_);
    condition_ = dds_create_readcondition(reader_, DDS_ANY_STATE);
    dds_waitset_attach(waitset_, condition_, reader_);
  }
  CycloneReader(const CycloneReader&) = delete;
  CycloneReader& operator=(const CycloneReader&) = delete;
  ~CycloneReader() {
    if (participant_ > 0) dds_delete(participant_);
  }

  bool ok() const { return participant_ > 0 && reader_ > 0 && waitset_ > 0 && condition_ > 0; }

  /// Takes the next sample, waiting up to `timeout` for one; f(const T&) converts it (the loaned
  /// sample is returned afterwards). Returns nullopt on timeout.
  template <typename F>
  auto take(F&& f, std::chrono::milliseconds timeout = std::chrono::seconds(10))
      -> std::optional<decltype(f(std::declval<const T&>()))> {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      void* samples[1] = {nullptr};
      dds_sample_info_t info[1];
      const dds_return_t n = dds_take(reader_, samples, info, 1, 1);
      if (n > 0) {
        std::optional<decltype(f(std::declval<const T&>()))> out;
        if (info[0].valid_data) out = f(*static_cast<const T*>(samples[0]));
        dds_return_loan(reader_, samples, n);
        if (out) return out;
        continue;
      }
      const auto left = deadline - std::chrono::steady_clock::now();
      if (left <= std::chrono::nanoseconds::zero()) return std::nullopt;
      dds_waitset_wait(waitset_, nullptr, 0,
                       std::chrono::duration_cast<std::chrono::nanoseconds>(left).count());
    }
  }

 private:
  dds_entity_t participant_ = 0;
  dds_entity_t reader_ = 0;
  dds_entity_t waitset_ = 0;
  dds_entity_t condition_ = 0;
};

}  // namespace liod::publish::testing
