/// bind() for Cyclone's receive sockets: see dds_bind.hpp.
#include "dds_bind.hpp"

#include <dlfcn.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cstring>

namespace liod::publish::detail {

namespace {
thread_local const BindRedirect* t_redirect = nullptr;

bool socket_option_set(int fd, int level, int name) {
  int v = 0;
  socklen_t len = sizeof v;
  return ::getsockopt(fd, level, name, &v, &len) == 0 && v != 0;
}

using BindFunction = int (*)(int, const sockaddr*, socklen_t);

/// The bind() this one hides: libc's, or a sanitizer's interceptor loaded before libc.
BindFunction next_bind() {
  static const BindFunction next = [] {
    BindFunction f = nullptr;
    void* symbol = ::dlsym(RTLD_NEXT, "bind");
    static_assert(sizeof f == sizeof symbol);
    std::memcpy(&f, &symbol, sizeof f);
    return f;
  }();
  return next;
}

int system_bind(int fd, const sockaddr* addr, socklen_t len) {
  if (const BindFunction f = next_bind()) return f(fd, addr, len);
  return static_cast<int>(::syscall(SYS_bind, fd, addr, len));
}
}  // namespace

ScopedBindRedirect::ScopedBindRedirect(const BindRedirect& redirect) {
  t_redirect = &redirect;
}
ScopedBindRedirect::~ScopedBindRedirect() {
  t_redirect = nullptr;
}

int redirected_bind(int fd, const sockaddr* addr, socklen_t len) {
  const BindRedirect* r = t_redirect;
  if (r == nullptr || addr == nullptr || addr->sa_family != AF_INET || len < sizeof(sockaddr_in)) {
    return system_bind(fd, addr, len);
  }
  sockaddr_in a{};
  std::memcpy(&a, addr, sizeof a);
  int type = 0;
  socklen_t type_len = sizeof type;
  if (a.sin_addr.s_addr != htonl(INADDR_ANY) ||
      ::getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &type_len) != 0 || type != SOCK_DGRAM) {
    return system_bind(fd, addr, len);
  }
  if (socket_option_set(fd, SOL_SOCKET, SO_REUSEADDR)) {
    // Multicast receive: INADDR_ANY, but only this interface's datagrams and joined groups.
    if (::setsockopt(fd, SOL_SOCKET, SO_BINDTODEVICE, r->device.c_str(),
                     static_cast<socklen_t>(r->device.size())) != 0) {
      return -1;
    }
    const int off = 0;
    (void)::setsockopt(fd, IPPROTO_IP, IP_MULTICAST_ALL, &off, sizeof off);
    return system_bind(fd, addr, len);
  }
  a.sin_addr = r->unicast;
  return system_bind(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a);
}

}  // namespace liod::publish::detail

// Resolved for libddsc ahead of libc's bind (the executable's definition comes first).
extern "C" int bind(int fd, const sockaddr* addr, socklen_t len) noexcept {
  return liod::publish::detail::redirected_bind(fd, addr, len);
}
