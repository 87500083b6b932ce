/// @file fuzz_config.cpp
/// The liod YAML configuration: parse_config on arbitrary text (no exception may escape); an
/// accepted configuration is printed with print_config, which must load back. Every line of the
/// input is also applied as a `--set key=value` override to the default configuration.

#include <string>
#include <vector>

#include "fuzz_common.hpp"
#include "liod/config/config.hpp"

namespace config = liod::config;
using liod::fuzz::check;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto parsed = config::parse_config(text, "fuzz.yaml");
  if (parsed) {
    const std::string printed = config::print_config(*parsed);
    auto again = config::parse_config(printed, "printed.yaml");
    if (!again) {
      std::fprintf(stderr, "print_config output does not load back:\n%s\n",
                   again.error().to_string().c_str());
      std::abort();
    }
  } else {
    check(!parsed.error().messages.empty(), "config: an error has messages");
  }

  std::vector<std::string> overrides;
  std::string_view rest = text;
  while (!rest.empty() && overrides.size() < 16) {
    const std::size_t eol = rest.find('\n');
    overrides.emplace_back(rest.substr(0, eol));
    rest = eol == std::string_view::npos ? std::string_view{} : rest.substr(eol + 1);
  }
  config::LiodConfig defaults;
  const auto applied = config::apply_overrides(defaults, overrides);
  if (!applied) check(!applied.error().messages.empty(), "config --set: an error has messages");
  return 0;
}
