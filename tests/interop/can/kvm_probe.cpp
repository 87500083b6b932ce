// Decides whether KVM can run a guest on this host, by running one: a few real-mode instructions
// (out 0x42 to port 0x10, then hlt) in a fresh VM through the KVM API. A /dev/kvm that opens but
// cannot run guests (nested virtualisation off: the device exists, KVM_RUN never gets the vCPU
// going) is told apart from a working one in milliseconds, instead of by a guest that hangs after
// "Booting from ROM". tools/can-guest runs this before it picks `-accel kvm`.
//
//   liod_kvm_probe [DEVICE] [--timeout-ms N]
//     exit 0: the guest ran ("kvm-probe: usable: ...")
//     exit 1: it did not ("kvm-probe: unusable: <the step that failed and why>")
//     exit 2: usage
// Every step is bounded: KVM_RUN is interrupted by SIGALRM after the time-out.
#include <fcntl.h>
#include <linux/kvm.h>
#include <signal.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/time.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

namespace {

constexpr std::uint64_t kGuestCodeAddress = 0x1000;
constexpr std::size_t kGuestMemoryBytes = 0x1000;
constexpr std::uint16_t kProbePort = 0x10;
constexpr std::uint8_t kProbeValue = 0x42;
// mov dx, 0x10; mov al, 0x42; out dx, al; hlt
constexpr std::array<std::uint8_t, 7> kGuestCode = {0xba, 0x10, 0x00, 0xb0, 0x42, 0xee, 0xf4};

/// A file descriptor closed on scope exit.
struct Fd {
  int fd = -1;
  explicit Fd(int f) : fd(f) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

int unusable(const std::string& why) {
  std::printf("kvm-probe: unusable: %s\n", why.c_str());
  return 1;
}

std::string errno_text(const char* what) {
  return std::string(what) + ": " + std::strerror(errno);
}

void on_alarm(int /*signal*/) {}  // only interrupts KVM_RUN (EINTR)

/// KVM_RUN once, bounded by the alarm; false with the reason on error or time-out.
bool run_once(int vcpu, std::string& why) {
  if (::ioctl(vcpu, KVM_RUN, 0) == 0) return true;
  why = errno == EINTR ? "KVM_RUN did not return within the time-out (the vCPU does not run: "
                         "no nested virtualisation?)"
                       : errno_text("KVM_RUN");
  return false;
}

int probe(const char* device, int timeout_ms) {
  const Fd kvm(::open(device, O_RDWR | O_CLOEXEC));
  if (kvm.fd < 0) return unusable(errno_text((std::string("open ") + device).c_str()));
  const int api = ::ioctl(kvm.fd, KVM_GET_API_VERSION, 0);
  if (api != KVM_API_VERSION) {
    return unusable(api < 0 ? errno_text("KVM_GET_API_VERSION")
                            : "KVM API version " + std::to_string(api) + ", expected " +
                                  std::to_string(KVM_API_VERSION));
  }
  const Fd vm(::ioctl(kvm.fd, KVM_CREATE_VM, 0));
  if (vm.fd < 0) return unusable(errno_text("KVM_CREATE_VM"));

  void* mem = ::mmap(nullptr, kGuestMemoryBytes, PROT_READ | PROT_WRITE,
                     MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
  if (mem == MAP_FAILED) return unusable(errno_text("mmap guest memory"));
  std::memcpy(mem, kGuestCode.data(), kGuestCode.size());
  kvm_userspace_memory_region region{};
  region.slot = 0;
  region.guest_phys_addr = kGuestCodeAddress;
  region.memory_size = kGuestMemoryBytes;
  region.userspace_addr = reinterpret_cast<std::uint64_t>(mem);
  if (::ioctl(vm.fd, KVM_SET_USER_MEMORY_REGION, &region) < 0) {
    return unusable(errno_text("KVM_SET_USER_MEMORY_REGION"));
  }
  const Fd vcpu(::ioctl(vm.fd, KVM_CREATE_VCPU, 0));
  if (vcpu.fd < 0) return unusable(errno_text("KVM_CREATE_VCPU"));
  const int run_size = ::ioctl(kvm.fd, KVM_GET_VCPU_MMAP_SIZE, 0);
  if (run_size <= 0) return unusable(errno_text("KVM_GET_VCPU_MMAP_SIZE"));
  void* run_mem = ::mmap(nullptr, static_cast<std::size_t>(run_size), PROT_READ | PROT_WRITE,
                         MAP_SHARED, vcpu.fd, 0);
  if (run_mem == MAP_FAILED) return unusable(errno_text("mmap kvm_run"));
  auto* run = static_cast<kvm_run*>(run_mem);

  kvm_sregs sregs{};
  if (::ioctl(vcpu.fd, KVM_GET_SREGS, &sregs) < 0) return unusable(errno_text("KVM_GET_SREGS"));
  sregs.cs.base = 0;
  sregs.cs.selector = 0;
  if (::ioctl(vcpu.fd, KVM_SET_SREGS, &sregs) < 0) return unusable(errno_text("KVM_SET_SREGS"));
  kvm_regs regs{};
  regs.rip = kGuestCodeAddress;
  regs.rflags = 0x2;  // bit 1 is reserved and must be set
  if (::ioctl(vcpu.fd, KVM_SET_REGS, &regs) < 0) return unusable(errno_text("KVM_SET_REGS"));

  // SIGALRM without SA_RESTART: a KVM_RUN that never comes back returns EINTR.
  struct sigaction sa {};
  sa.sa_handler = on_alarm;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;
  ::sigaction(SIGALRM, &sa, nullptr);
  itimerval timer{};
  timer.it_value.tv_sec = timeout_ms / 1000;
  timer.it_value.tv_usec = static_cast<suseconds_t>((timeout_ms % 1000) * 1000);
  timer.it_interval = timer.it_value;  // again, should the first one land outside KVM_RUN
  ::setitimer(ITIMER_REAL, &timer, nullptr);

  std::string why;
  bool saw_out = false;
  // Expected exits: KVM_EXIT_IO (the out), then KVM_EXIT_HLT. A few more are tolerated (an
  // interrupt window or similar); anything else is a failure.
  for (int step = 0; step < 8; ++step) {
    if (!run_once(vcpu.fd, why)) return unusable(why);
    switch (run->exit_reason) {
      case KVM_EXIT_IO: {
        const auto* data = reinterpret_cast<const std::uint8_t*>(run) + run->io.data_offset;
        if (run->io.direction != KVM_EXIT_IO_OUT || run->io.port != kProbePort ||
            run->io.size != 1 || *data != kProbeValue) {
          return unusable("unexpected port I/O from the guest (port " +
                          std::to_string(run->io.port) + ")");
        }
        saw_out = true;
        break;
      }
      case KVM_EXIT_HLT:
        if (!saw_out) return unusable("the guest halted before its port write");
        std::printf("kvm-probe: usable: %s ran a guest (port write and hlt seen)\n", device);
        return 0;
      case KVM_EXIT_INTR:
        break;
      case KVM_EXIT_FAIL_ENTRY:
        return unusable("KVM_EXIT_FAIL_ENTRY, hardware entry failure reason " +
                        std::to_string(run->fail_entry.hardware_entry_failure_reason));
      case KVM_EXIT_INTERNAL_ERROR:
        return unusable("KVM_EXIT_INTERNAL_ERROR, suberror " +
                        std::to_string(run->internal.suberror));
      default:
        return unusable("unexpected exit reason " + std::to_string(run->exit_reason));
    }
  }
  return unusable("the guest did not halt after 8 exits");
}

}  // namespace

int main(int argc, char** argv) {
  const char* device = "/dev/kvm";
  int timeout_ms = 2000;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--timeout-ms" && i + 1 < argc) {
      timeout_ms = std::atoi(argv[++i]);
      if (timeout_ms <= 0) {
        std::fprintf(stderr, "kvm-probe: --timeout-ms takes a positive number\n");
        return 2;
      }
    } else if (!arg.empty() && arg[0] == '-') {
      std::fprintf(stderr, "usage: liod_kvm_probe [DEVICE] [--timeout-ms N]\n");
      return 2;
    } else {
      device = argv[i];
    }
  }
  return probe(device, timeout_ms);
}
