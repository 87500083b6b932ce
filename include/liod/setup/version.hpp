#pragma once
/// @file version.hpp
/// liod's version, the same for the daemon and every tool (`--version`). It is compiled into one
/// small generated source (build/src/setup/version.cpp from the CMake variable LIOD_VERSION,
/// default the project version), so a packaging build with another version recompiles one file.

namespace liod::setup {

/// The version string, e.g. "0.1.0".
const char* version();

}  // namespace liod::setup
