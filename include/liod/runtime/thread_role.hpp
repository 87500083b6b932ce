#pragma once
/// @file thread_role.hpp
/// Which pipeline thread this is, and whether it is doing housekeeping (the 1 Hz STATUS line, the
/// diagnostics message, log lines of rare events) rather than the per-datagram / per-sample /
/// per-scan hot path. The daemon marks its threads (also naming them for ps / top / gdb); the
/// steady-state allocation test attributes every heap allocation by these marks.
///
/// Thread-safety: every function acts on the calling thread's own state.

#include <pthread.h>

#include <cstdint>

namespace liod::runtime {

enum class ThreadRole : std::uint8_t { kOther, kLidar, kImu, kEstimator, kPublisher };
inline constexpr int kThreadRoles = 5;

namespace thread_role_detail {
inline thread_local ThreadRole t_role = ThreadRole::kOther;
inline thread_local int t_housekeeping = 0;
}  // namespace thread_role_detail

/// Marks the calling thread and names it (`name`: at most 15 characters, e.g. "liod-estimator"
/// is 14).
inline void set_thread_role(ThreadRole role, const char* name) noexcept {
  thread_role_detail::t_role = role;
  (void)pthread_setname_np(pthread_self(), name);
}

[[nodiscard]] inline ThreadRole thread_role() noexcept {
  return thread_role_detail::t_role;
}

[[nodiscard]] inline bool in_housekeeping() noexcept {
  return thread_role_detail::t_housekeeping > 0;
}

/// The calling thread starts / ends housekeeping, for a span a scope cannot express (e.g. one a
/// callee brackets with two callbacks); the calls nest and must pair, as HousekeepingScope's do.
inline void begin_housekeeping() noexcept {
  ++thread_role_detail::t_housekeeping;
}
inline void end_housekeeping() noexcept {
  --thread_role_detail::t_housekeeping;
}

/// While alive, the calling thread does housekeeping (may allocate: strings of status lines).
class HousekeepingScope {
 public:
  HousekeepingScope() noexcept { begin_housekeeping(); }
  ~HousekeepingScope() { end_housekeeping(); }
  HousekeepingScope(const HousekeepingScope&) = delete;
  HousekeepingScope& operator=(const HousekeepingScope&) = delete;
};

}  // namespace liod::runtime
