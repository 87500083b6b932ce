#pragma once
/// @file ros_graph_writer.hpp
/// The ros_discovery_info writer (private to liod_publish; see liod/publish/ros_graph.hpp).

#include <dds/dds.h>

#include <expected>
#include <span>
#include <string>

namespace liod::publish::detail {

/// Creates the ros_discovery_info topic and writer on `participant` (reliable, transient local,
/// keep last 1, XCDR1, typehash USER_DATA) and writes one sample: the participant's GID with node
/// kRosNodeName in kRosNodeNamespace publishing `writers`. Returns the writer (kept alive by the
/// caller: transient local serves the sample to late joiners).
std::expected<dds_entity_t, std::string> write_ros_discovery_info(
    dds_entity_t participant, std::span<const dds_entity_t> writers);

}  // namespace liod::publish::detail
