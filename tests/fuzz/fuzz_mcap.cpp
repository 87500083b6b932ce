/// @file fuzz_mcap.cpp
/// The MCAP reader on arbitrary file bytes: the input is written to a temporary .mcap file,
/// opened, and read to the end or to its first error, all topics and then one topic selected.
/// Checks that errors have messages, that every message names a listed topic and that the
/// message counter matches what was returned.

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "fuzz_common.hpp"
#include "liod/bag/bag.hpp"
#include "readers.hpp"

using liod::fuzz::check;

namespace {

const std::string& temp_path() {
  static const std::string path = [] {
    const char* dir = std::getenv("TMPDIR");
    return std::string(dir != nullptr && *dir != '\0' ? dir : "/tmp") + "/liod_fuzz_mcap_" +
           std::to_string(::getpid()) + ".mcap";
  }();
  return path;
}

void read_all(bool select_first) {
  auto bag = liod::bag::open_mcap_bag(temp_path());
  if (!bag) {
    check(!bag.error().empty(), "mcap: open error has a message");
    return;
  }
  liod::bag::BagReader& r = **bag;
  if (select_first && !r.topics().empty()) r.select({0});
  liod::bag::BagMessage m;
  std::uint64_t n = 0;
  for (;;) {
    auto more = r.next(m);
    if (!more) {
      check(!more.error().empty(), "mcap: next() error has a message");
      check(!r.next(m).has_value(), "mcap: the error stays");
      break;
    }
    if (!*more) break;
    check(m.topic < r.topics().size(), "mcap: a message names a listed topic");
    if (select_first) check(m.topic == 0, "mcap: only the selected topic");
    ++n;
  }
  check(r.counters().messages == n, "mcap: counters().messages == messages returned");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  {
    std::ofstream f(temp_path(), std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  read_all(false);
  read_all(true);
  return 0;
}
