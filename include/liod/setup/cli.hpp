#pragma once
/// @file cli.hpp
/// A small command-line parser for liod's tools: `--name value` and `--name=value` options, flags,
/// typed getters with range checks, and messages that name the option, the value and what is
/// allowed. Errors are reported through CliError (exit code 2 by convention); ToolFailure ends a
/// tool with another exit status. Every tool answers `--version` ("<tool> <version>", exit 0)
/// unless it declares a "version" flag of its own.

#include <charconv>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "liod/setup/version.hpp"

namespace liod::setup {

struct CliError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A failure that ends a tool's run with an exit status of its own: its main prints
/// "<tool>: <what>" and returns `status`, so the named steps of a run need not pass it back.
struct ToolFailure : std::runtime_error {
  ToolFailure(int code, const std::string& message) : std::runtime_error(message), status(code) {}
  int status;
};

class Cli {
 public:
  /// `flags` take no value; every other known option takes one. Unknown options are errors.
  Cli(int argc, char** argv, std::set<std::string> options, std::set<std::string> flags = {})
      : flags_(std::move(flags)) {
    for (int i = 1; i < argc; ++i) {
      std::string arg = argv[i];
      if (arg.rfind("--", 0) != 0) {
        positional_.push_back(arg);
        continue;
      }
      std::string name = arg.substr(2);
      std::string value;
      bool has_value = false;
      if (const auto eq = name.find('='); eq != std::string::npos) {
        value = name.substr(eq + 1);
        name = name.substr(0, eq);
        has_value = true;
      }
      if (name == "version" && !has_value && !flags_.contains(name) && !options.contains(name)) {
        print_version_and_exit(argv[0]);
      }
      if (flags_.contains(name)) {
        if (has_value) throw CliError("--" + name + " takes no value");
        values_[name].push_back("1");
        continue;
      }
      if (!options.contains(name)) throw CliError("unknown option --" + name + " (see --help)");
      if (!has_value) {
        if (i + 1 >= argc) throw CliError("--" + name + " needs a value");
        value = argv[++i];
      }
      values_[name].push_back(value);
    }
  }

  bool flag(const std::string& name) const { return values_.contains(name); }
  bool has(const std::string& name) const { return values_.contains(name); }
  const std::vector<std::string>& positional() const { return positional_; }

  /// All values given for a repeatable option, in order.
  std::vector<std::string> all(const std::string& name) const {
    const auto it = values_.find(name);
    return it == values_.end() ? std::vector<std::string>{} : it->second;
  }

  std::string str(const std::string& name, const std::string& def) const {
    const auto it = values_.find(name);
    return it == values_.end() ? def : it->second.back();
  }
  std::string required(const std::string& name) const {
    const auto it = values_.find(name);
    if (it == values_.end()) throw CliError("--" + name + " is required (see --help)");
    return it->second.back();
  }

  double real(const std::string& name, double def, double lo, double hi) const {
    if (!has(name)) return def;
    const std::string s = str(name, "");
    double v = 0.0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (r.ec != std::errc() || r.ptr != s.data() + s.size()) {
      throw CliError("--" + name + " '" + s + "' is not a number");
    }
    if (v < lo || v > hi) {
      throw CliError("--" + name + " " + s + " is out of range: allowed " + num(lo) + " to " +
                     num(hi));
    }
    return v;
  }

  std::int64_t integer(const std::string& name, std::int64_t def, std::int64_t lo,
                       std::int64_t hi) const {
    if (!has(name)) return def;
    const std::string s = str(name, "");
    std::int64_t v = 0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (r.ec != std::errc() || r.ptr != s.data() + s.size()) {
      throw CliError("--" + name + " '" + s + "' is not an integer");
    }
    if (v < lo || v > hi) {
      throw CliError("--" + name + " " + s + " is out of range: allowed " + std::to_string(lo) +
                     " to " + std::to_string(hi));
    }
    return v;
  }

  /// A list of n numbers separated by commas or spaces.
  std::vector<double> reals(const std::string& name, std::size_t n, std::vector<double> def) const {
    if (!has(name)) return def;
    std::string s = str(name, "");
    for (char& c : s) {
      if (c == ',') c = ' ';
    }
    std::vector<double> out;
    std::size_t i = 0;
    while (i < s.size()) {
      while (i < s.size() && s[i] == ' ') ++i;
      if (i >= s.size()) break;
      double v = 0.0;
      const auto r = std::from_chars(s.data() + i, s.data() + s.size(), v);
      if (r.ec != std::errc())
        throw CliError("--" + name + " '" + str(name, "") + "': not numbers");
      out.push_back(v);
      i = static_cast<std::size_t>(r.ptr - s.data());
    }
    if (out.size() != n) {
      throw CliError("--" + name + " '" + str(name, "") + "' needs " + std::to_string(n) +
                     " numbers");
    }
    return out;
  }

 private:
  [[noreturn]] static void print_version_and_exit(const char* argv0) {
    const std::string_view path = argv0 == nullptr ? "liod" : argv0;
    const auto slash = path.rfind('/');
    const std::string_view name = slash == std::string_view::npos ? path : path.substr(slash + 1);
    std::printf("%.*s %s\n", static_cast<int>(name.size()), name.data(), version());
    std::exit(0);
  }

  static std::string num(double v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof(buf), v);
    return std::string(buf, r.ptr);
  }

  std::set<std::string> flags_;
  std::map<std::string, std::vector<std::string>> values_;
  std::vector<std::string> positional_;
};

}  // namespace liod::setup
