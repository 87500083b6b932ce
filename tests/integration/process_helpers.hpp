#pragma once
/// @file process_helpers.hpp
/// What the integration tests need to run liod's programs as a user or systemd would: files read
/// whole, shell commands with a log, free UDP ports, child processes with an environment and a
/// deadline, and the systemd side of sd_notify.

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <list>
#include <mutex>
#include <optional>
#include <regex>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace liod::test_support {

namespace fs = std::filesystem;

#if defined(__SANITIZE_THREAD__)
inline constexpr bool kUnderTsan = true;
#else
inline constexpr bool kUnderTsan = false;
#endif
/// Wall-clock bounds of the daemon tests are multiplied by this (ThreadSanitizer slows the
/// daemon 5-10x).
inline constexpr double kTimeScale = kUnderTsan ? 4.0 : 1.0;

/// Settings that let the daemon keep up with a recording played at its own pace under
/// ThreadSanitizer (an estimator 10x cheaper: fewer points, one fewer iteration, a larger socket
/// buffer for the slower receive thread); none otherwise. Pass them before a test's own --set
/// overrides, which win. The threads, rings and DDS traffic under test are the same.
inline std::vector<std::string> sanitizer_overrides() {
  if (!kUnderTsan) return {};
  return {
      "--set", "preprocess.point_filter_num=16", "--set", "preprocess.filter_size_surf=1.0",
      "--set", "update.max_iteration=2",         "--set", "lidar.receive_buffer_bytes=33554432"};
}

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// Runs `cmd` through the shell with stdout and stderr into `log`; returns the wait status.
/// The build tree a built tool lies in (BUILD/tools/NAME/NAME), for the scripts that take it
/// as LIOD_BUILD_DIR (tools/messy-world, tools/callgrind-scan).
inline fs::path build_dir_of(const fs::path& tool) {
  return tool.parent_path().parent_path().parent_path();
}

inline int sh(const std::string& cmd, const fs::path& log) {
  return std::system((cmd + " > " + log.string() + " 2>&1").c_str());
}

inline std::uint16_t free_udp_port() {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a));
  socklen_t len = sizeof(a);
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

/// A UDP socket bound to `address`:`port` the way a second daemon or a port hijacker binds it
/// (SO_REUSEADDR and SO_REUSEPORT first). Returns the socket (the caller closes it) and sets
/// `error` to bind's errno (0: bound).
inline int bind_udp_sharing(const char* address, std::uint16_t port, int& error) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  const int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEPORT, &one, sizeof(one));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  ::inet_pton(AF_INET, address, &a.sin_addr);
  error = ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0 ? 0 : errno;
  return fd;
}

inline pid_t spawn(const std::vector<std::string>& args, const fs::path& log,
                   const std::vector<std::string>& extra_env) {
  std::vector<std::string> env_store;
  for (char** e = environ; *e != nullptr; ++e) env_store.emplace_back(*e);
  for (const auto& e : extra_env) env_store.push_back(e);
  std::vector<char*> envp;
  for (auto& e : env_store) envp.push_back(e.data());
  envp.push_back(nullptr);
  std::vector<std::string> a = args;
  std::vector<char*> argv;
  for (auto& x : a) argv.push_back(x.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  pid_t pid = -1;
  if (posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), envp.data()) != 0) pid = -1;
  posix_spawn_file_actions_destroy(&fa);
  return pid;
}

/// Waits for a child with a deadline; returns its wait status, or -1 on time-out.
inline int wait_child(pid_t pid, std::chrono::seconds limit) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  int status = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    if (::waitpid(pid, &status, WNOHANG) == pid) return status;
    // No event to wait on for a child's exit without a SIGCHLD handler: re-check every 20 ms
    // (this bounds the polling, it does not order anything).
    ::poll(nullptr, 0, 20);
  }
  return -1;
}

/// Kills (SIGKILL) and reaps a child at scope exit unless it was reaped: a failed assertion must
/// not leave a daemon running.
struct ChildReaper {
  explicit ChildReaper(pid_t child) : pid(child) {}
  ChildReaper(const ChildReaper&) = delete;
  ChildReaper& operator=(const ChildReaper&) = delete;
  pid_t pid;
  bool reaped = false;
  ~ChildReaper() {
    if (!reaped) {
      ::kill(pid, SIGKILL);
      (void)wait_child(pid, std::chrono::seconds(10));
    }
  }
};

/// The systemd side of sd_notify: an AF_UNIX datagram socket read by its own thread.
class NotifySocket {
 public:
  explicit NotifySocket(const fs::path& path) : path_(path) {
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path.c_str(), sizeof(a.sun_path) - 1);
    fs::remove(path);
    ok_ = ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0;
    reader_ = std::thread([this] {
      while (!stop_.load()) {
        pollfd p{fd_, POLLIN, 0};
        if (::poll(&p, 1, 50) <= 0) continue;
        char buf[4096];
        const ssize_t n = ::recv(fd_, buf, sizeof(buf), 0);
        if (n <= 0) continue;
        const std::lock_guard lock(mu_);
        messages_.emplace_back(buf, static_cast<std::size_t>(n));
        cv_.notify_all();
      }
    });
  }
  ~NotifySocket() {
    stop_ = true;
    reader_.join();
    ::close(fd_);
    fs::remove(path_);
  }
  [[nodiscard]] bool ok() const { return ok_; }
  /// Waits until a message matches `re` (or the time runs out); returns the match.
  std::optional<std::smatch> wait_for(const std::regex& re, std::chrono::milliseconds limit) {
    std::unique_lock lock(mu_);
    std::optional<std::smatch> found;
    cv_.wait_for(lock, limit, [&] {
      for (const std::string& m : messages_) {
        std::smatch match;
        if (std::regex_search(m, match, re)) {
          found = match;
          return true;
        }
      }
      return false;
    });
    return found;
  }
  /// Waits until a message containing `needle` has arrived (or the time runs out).
  bool wait_for(const std::string& needle, std::chrono::milliseconds limit) {
    std::unique_lock lock(mu_);
    return cv_.wait_for(lock, limit, [&] {
      for (const std::string& m : messages_) {
        if (m.find(needle) != std::string::npos) return true;
      }
      return false;
    });
  }
  /// Every message so far.
  std::vector<std::string> messages() const {
    const std::lock_guard lock(mu_);
    return {messages_.begin(), messages_.end()};
  }
  std::string all() const {
    const std::lock_guard lock(mu_);
    std::string s;
    for (const auto& m : messages_) s += m + " | ";
    return s;
  }

 private:
  fs::path path_;
  int fd_ = -1;
  bool ok_ = false;
  std::atomic<bool> stop_{false};
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::list<std::string> messages_;  // stable: matches refer into it
  std::thread reader_;
};

/// An MTi on the master side of a pty: acknowledges the start-up commands and then streams
/// MTData2 at 200 Hz in real time (SampleTimeFine advancing with the host clock), as a device
/// does, until stopped.

}  // namespace liod::test_support
