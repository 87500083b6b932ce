// seccomp_exec: runs a program under the system-call filter a systemd unit file declares, as
// systemd would load it (tests/integration/test_unit_seccomp.cpp; this machine's tests run without
// systemd as PID 1). The unit's SystemCallFilter= lines (allow list, ~ removals, later additions;
// @groups expanded by `systemd-analyze syscall-filter`), SystemCallErrorNumber= (the action for
// anything else; without it the process is killed, as systemd does) and
// SystemCallArchitectures=native (libseccomp's native-only filter) are applied with
// no_new_privs, then PROGRAM is executed.
//   seccomp_exec --probe                      exit 0 if seccomp filters work here, 77 if not
//   seccomp_exec UNIT [--kill] --try NAME     load the filter, call NAME(0, ...), print the errno
//   seccomp_exec UNIT [--kill] -- PROGRAM ARGS...
// --kill replaces the unit's error number by killing the process (any call outside the list
// then ends it with SIGSYS: stricter than EPERM, which a program may survive).
#include <seccomp.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

/// The names a group expands to (recursively), from systemd's own table.
void expand(const std::string& name, std::set<std::string>& out, int depth = 0) {
  if (name.empty() || name[0] != '@') {
    out.insert(name);
    return;
  }
  if (depth > 8) return;
  const std::string cmd = "systemd-analyze syscall-filter " + name + " 2>/dev/null";
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return;
  char line[256];
  bool first = true;
  while (std::fgets(line, sizeof line, p) != nullptr) {
    std::string s(line);
    s.erase(0, s.find_first_not_of(" \t"));
    s.erase(s.find_last_not_of(" \t\r\n") + 1);
    if (first) {  // the group's own name
      first = false;
      continue;
    }
    if (s.empty() || s[0] == '#') continue;
    expand(s, out, depth + 1);
  }
  ::pclose(p);
}

struct UnitFilter {
  std::set<std::string> allowed;
  int error_number = -1;  // -1: kill
  bool native_only = false;
  bool has_filter = false;
  bool deny_list = false;  // the first line was a ~ list (liod.service's is not)
};

int errno_of(const std::string& name) {
  static const std::map<std::string, int> kNames = {{"EPERM", EPERM},           {"EACCES", EACCES},
                                                    {"ENOSYS", ENOSYS},         {"EINVAL", EINVAL},
                                                    {"EOPNOTSUPP", EOPNOTSUPP}, {"EIO", EIO}};
  const auto it = kNames.find(name);
  if (it != kNames.end()) return it->second;
  return std::stoi(name);
}

UnitFilter parse_unit(const std::string& path) {
  UnitFilter f;
  std::ifstream in(path);
  std::string line;
  bool allow_list = true;
  while (std::getline(in, line)) {
    const auto eq = line.find('=');
    if (eq == std::string::npos || line[0] == '#') continue;
    const std::string key = line.substr(0, eq);
    std::string value = line.substr(eq + 1);
    if (key == "SystemCallErrorNumber") f.error_number = errno_of(value);
    if (key == "SystemCallArchitectures") f.native_only = value == "native";
    if (key != "SystemCallFilter") continue;
    const bool invert = !value.empty() && value[0] == '~';
    if (invert) value.erase(0, 1);
    if (!f.has_filter) allow_list = !invert;
    f.has_filter = true;
    std::set<std::string> names;
    std::istringstream words(value);
    for (std::string w; words >> w;) expand(w.substr(0, w.find(':')), names);
    for (const std::string& n : names) {
      // In an allow list, plain entries add and ~ entries remove; in a deny list the reverse.
      if (allow_list != invert) {
        f.allowed.insert(n);
      } else {
        f.allowed.erase(n);
      }
    }
  }
  f.deny_list = !allow_list;
  return f;
}

scmp_filter_ctx build(const UnitFilter& f, bool kill) {
  const std::uint32_t fallback = kill || f.error_number < 0
                                     ? SCMP_ACT_KILL_PROCESS
                                     : SCMP_ACT_ERRNO(static_cast<std::uint16_t>(f.error_number));
  scmp_filter_ctx ctx = seccomp_init(fallback);
  if (ctx == nullptr) return nullptr;
  // Native architecture only is libseccomp's default; other ABIs get the fallback action.
  seccomp_attr_set(ctx, SCMP_FLTATR_ACT_BADARCH, fallback);
  for (const std::string& name : f.allowed) {
    const int nr = seccomp_syscall_resolve_name(name.c_str());
    if (nr == __NR_SCMP_ERROR) continue;  // not a call on this architecture (systemd skips too)
    if (seccomp_rule_add(ctx, SCMP_ACT_ALLOW, nr, 0) != 0) continue;  // pseudo numbers
  }
  return ctx;
}

int probe() {
  const pid_t pid = ::fork();
  if (pid == 0) {
    scmp_filter_ctx ctx = seccomp_init(SCMP_ACT_ALLOW);
    if (ctx == nullptr || seccomp_rule_add(ctx, SCMP_ACT_ERRNO(EPERM), SCMP_SYS(getppid), 0) != 0)
      ::_exit(3);
    if (const int rc = seccomp_load(ctx); rc != 0) {
      std::fprintf(stderr, "seccomp_load: %s\n", std::strerror(-rc));
      ::_exit(4);
    }
    const long r = ::syscall(SYS_getppid);
    ::_exit(r == -1 && errno == EPERM ? 0 : 5);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
    std::printf("seccomp works: a filtered getppid() returned EPERM\n");
    return 0;
  }
  std::printf(
      "seccomp does not work here (probe child status %d): a filter cannot be loaded or "
      "is not enforced\n",
      status);
  return 77;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::strcmp(argv[1], "--probe") == 0) return probe();
  if (argc < 4) {
    std::fprintf(stderr,
                 "usage: seccomp_exec --probe | UNIT [--kill] (--try NAME | -- PROG ...)\n");
    return 2;
  }
  const UnitFilter f = parse_unit(argv[1]);
  int i = 2;
  const bool kill = std::strcmp(argv[i], "--kill") == 0;
  if (kill) ++i;
  if (!f.has_filter || f.deny_list || !f.native_only) {
    std::fprintf(stderr,
                 "seccomp_exec: %s: expected an allow-list SystemCallFilter= and "
                 "SystemCallArchitectures=native\n",
                 argv[1]);
    return 2;
  }
  std::fprintf(stderr, "seccomp_exec: %zu names allowed, otherwise %s\n", f.allowed.size(),
               kill || f.error_number < 0 ? "kill" : std::strerror(f.error_number));
  scmp_filter_ctx ctx = build(f, kill);
  if (ctx == nullptr) return 3;
  if (const int rc = seccomp_load(ctx); rc != 0) {
    std::fprintf(stderr, "seccomp_exec: seccomp_load: %s\n", std::strerror(-rc));
    return 3;
  }
  if (i + 1 < argc && std::strcmp(argv[i], "--try") == 0) {
    const int nr = seccomp_syscall_resolve_name(argv[i + 1]);
    errno = 0;
    const long r = ::syscall(nr, 0, 0, 0, 0, 0, 0);
    std::printf("%s: returned %ld errno %d\n", argv[i + 1], r, r == -1 ? errno : 0);
    return 0;
  }
  if (i + 1 >= argc || std::strcmp(argv[i], "--") != 0) return 2;
  ::execv(argv[i + 1], argv + i + 1);
  std::fprintf(stderr, "seccomp_exec: exec %s: %s\n", argv[i + 1], std::strerror(errno));
  return 127;
}
