#pragma once
/// @file unit_drop_in.hpp
/// The systemd drop-in that fits liod.service to one configuration (`liod --print-unit-drop-in`).
/// The unit has PrivateDevices=yes (no device nodes but the pseudo devices) and
/// RestrictRealtime=yes; the drop-in brings in exactly the device the configuration opens
/// (BindPaths= into the private /dev and its DeviceAllow=) and allows SCHED_FIFO when
/// runtime.realtime_priority asks for it.

#include <string>

#include "liod/config/config.hpp"

namespace liod::app {

/// The drop-in text for `cfg` ([Service] section, with comments naming the keys it follows).
std::string unit_drop_in(const config::LiodConfig& cfg, const std::string& config_path);

}  // namespace liod::app
