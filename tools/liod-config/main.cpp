/// @file main.cpp
/// liod-config: configuration utilities. `import` turns a FAST-LIO2 configuration file (or a liod
/// one) into the liod file a user edits afterwards; the logic is liod_config's (fastlio.hpp), the
/// same the daemon reads such a file with.

#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "liod/config/config.hpp"
#include "liod/config/fastlio.hpp"
#include "liod/setup/cli.hpp"

namespace {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

constexpr const char* kUsage =
    R"(liod-config: turn a FAST-LIO2 configuration file into a liod one

usage: liod-config import FILE [-o OUT] [--set key.path=value ...] [--force]

import   Reads FILE, a FAST-LIO2 configuration (hku-mars/FAST_LIO config/*.yaml, ROS 1 or ROS 2
         layout, launch-file parameters such as point_filter_num at the top level) or a liod
         one, exactly as `liod --config FILE` reads it, and writes the equivalent liod file:
         the keys FILE set (and --set) with their descriptions, units, defaults and the FAST-LIO2
         key each came from; what did not carry over as a comment at the top, keys to set
         (lidar.metadata, lidar.port, imu.source, ...) commented out where they belong. The
         warnings also go to stderr. Loading the written file gives the same configuration as
         loading FILE (liod --print-config shows it); liod-config checks that before writing.
         config/FASTLIO.md has the table of every FAST-LIO2 key.

options:
  -o, --output OUT   write to OUT (default: standard output); an existing OUT needs --force
  --set K=V          override a liod key after FILE (repeatable), e.g. --set lidar.metadata=m.json
  --force            overwrite OUT
  --help

Exit status: 0 written; 2 FILE is invalid (the messages name file, line, key and value) or the
usage is wrong; 1 OUT cannot be written.
)";

/// `-o X` as `--output X` (the shared parser takes long options only).
std::vector<std::string> normalised_arguments(int argc, char** argv) {
  std::vector<std::string> args;
  for (int i = 0; i < argc; ++i) {
    const std::string arg = argv[i];
    args.push_back(arg == "-o" ? std::string{"--output"} : arg);
  }
  return args;
}

int import_file(const liod::setup::Cli& cli) {
  if (cli.positional().size() != 2) {
    throw liod::setup::CliError("import takes one FILE (see --help)");
  }
  const std::string source = cli.positional()[1];
  const std::vector<std::string> sets = cli.all("set");
  auto loaded = liod::config::load_config_file_with_warnings(source, sets);
  if (!loaded) {
    std::fprintf(stderr, "liod-config: %s\n", loaded.error().to_string().c_str());
    return kExitUsage;
  }
  for (const std::string& warning : loaded->warnings) {
    std::fprintf(stderr, "liod-config: warning: %s\n", warning.c_str());
  }
  const std::string text = liod::config::print_imported_config(*loaded, source);
  // The written file must give the same configuration: checked before anything is written.
  const auto reloaded = liod::config::parse_config(text, "the imported file");
  if (!reloaded ||
      liod::config::print_config(*reloaded) != liod::config::print_config(loaded->config)) {
    const std::string why = reloaded ? std::string{} : ": " + reloaded.error().to_string();
    std::fprintf(stderr,
                 "liod-config: internal error: the imported file does not reload to the same "
                 "configuration%s\n",
                 why.c_str());
    return kExitFailure;
  }
  if (!cli.has("output")) {
    std::fputs(text.c_str(), stdout);
    return kExitOk;
  }
  const std::filesystem::path out = cli.str("output", "");
  if (std::filesystem::exists(out) && !cli.flag("force")) {
    std::fprintf(stderr, "liod-config: %s exists (--force overwrites it)\n", out.c_str());
    return kExitFailure;
  }
  std::ofstream file(out, std::ios::binary | std::ios::trunc);
  file << text;
  file.close();
  if (!file) {
    std::fprintf(stderr, "liod-config: cannot write %s\n", out.c_str());
    return kExitFailure;
  }
  std::fprintf(stderr, "liod-config: wrote %s (%zu warnings)\n", out.c_str(),
               loaded->warnings.size());
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    std::vector<std::string> args = normalised_arguments(argc, argv);
    std::vector<char*> pointers;
    for (std::string& arg : args) pointers.push_back(arg.data());
    const liod::setup::Cli cli(static_cast<int>(pointers.size()), pointers.data(),
                               {"output", "set"}, {"help", "force"});
    if (cli.flag("help")) {
      std::fputs(kUsage, stdout);
      return kExitOk;
    }
    if (cli.positional().empty() || cli.positional()[0] != "import") {
      throw liod::setup::CliError("expected the command import (see --help)");
    }
    return import_file(cli);
  } catch (const liod::setup::CliError& e) {
    std::fprintf(stderr, "liod-config: %s\n", e.what());
    return kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "liod-config: %s\n", e.what());
    return kExitFailure;
  }
}
