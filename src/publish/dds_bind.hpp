#pragma once
/// @file dds_bind.hpp
/// Binding Cyclone's receive sockets to one interface (private to liod_publish). Cyclone DDS 0.10
/// binds its unicast and multicast receive sockets to INADDR_ANY, with no setting to change it.
/// liod_publish defines bind() (dds_bind.cpp), which the dynamic linker resolves for libddsc
/// before libc's: with no redirect active on the calling thread it calls the bind() it hides
/// (libc's, or a sanitizer's interceptor; found with dlsym(RTLD_NEXT));
/// while a ScopedBindRedirect is active (create_dds_domain, around dds_create_domain), an IPv4
/// UDP bind to INADDR_ANY is changed:
///   - a socket without SO_REUSEADDR (Cyclone's unicast receive sockets) binds `unicast`;
///   - a socket with SO_REUSEADDR (Cyclone's multicast receive sockets, which must bind
///     INADDR_ANY to be delivered group traffic) keeps INADDR_ANY, gets SO_BINDTODEVICE `device`
///     and IP_MULTICAST_ALL 0 (only the groups it joined).
/// Binds of other threads, other families and other addresses are untouched.
///
/// Thread-safety: the redirect is thread-local.

#include <netinet/in.h>
#include <sys/socket.h>

#include <string>

namespace liod::publish::detail {

struct BindRedirect {
  in_addr unicast{};
  std::string device;  ///< interface name for SO_BINDTODEVICE
};

class ScopedBindRedirect {
 public:
  explicit ScopedBindRedirect(const BindRedirect& redirect);
  ScopedBindRedirect(const ScopedBindRedirect&) = delete;
  ScopedBindRedirect& operator=(const ScopedBindRedirect&) = delete;
  ~ScopedBindRedirect();
};

/// bind(2) with the redirect of the calling thread applied.
int redirected_bind(int fd, const sockaddr* addr, socklen_t len);

}  // namespace liod::publish::detail
