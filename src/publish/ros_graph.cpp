/// ros_discovery_info: liod as the ROS 2 node /liod (ros_graph.hpp).
#include "liod/publish/ros_graph.hpp"

#include <algorithm>
#include <cstring>
#include <vector>

#include "rmw_dds_common.h"
#include "ros_graph_writer.hpp"

namespace liod::publish::detail {

namespace {

constexpr const char* kDiscoveryTopic = "ros_discovery_info";
constexpr std::string_view kDiscoveryType = "rmw_dds_common/msg/ParticipantEntitiesInfo";
constexpr dds_duration_t kMaxBlockingNs = 100'000'000;

std::expected<rmw_dds_common_msg_dds__Gid_, std::string> gid_of(dds_entity_t entity) {
  dds_guid_t guid{};
  const dds_return_t rc = dds_get_guid(entity, &guid);
  if (rc < 0) return std::unexpected(std::string("dds_get_guid failed: ") + dds_strretcode(rc));
  rmw_dds_common_msg_dds__Gid_ gid{};
  static_assert(sizeof gid.data == sizeof guid.v);
  std::memcpy(gid.data, guid.v, sizeof gid.data);
  return gid;
}

void copy_bounded(char* out, std::size_t capacity, std::string_view text) {
  const std::size_t n = std::min(capacity - 1, text.size());
  std::memcpy(out, text.data(), n);
  out[n] = '\0';
}

}  // namespace

std::expected<dds_entity_t, std::string> write_ros_discovery_info(
    dds_entity_t participant, std::span<const dds_entity_t> writers) {
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, kMaxBlockingNs);
  dds_qset_durability(qos, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
  const dds_data_representation_id_t rep = DDS_DATA_REPRESENTATION_XCDR1;
  dds_qset_data_representation(qos, 1, &rep);
  const std::string user_data = ros_type_hash_user_data(kDiscoveryType);
  dds_qset_userdata(qos, user_data.data(), user_data.size());
  const dds_entity_t topic =
      dds_create_topic(participant, &rmw_dds_common_msg_dds__ParticipantEntitiesInfo__desc,
                       kDiscoveryTopic, qos, nullptr);
  const dds_entity_t writer =
      topic < 0 ? topic : dds_create_writer(participant, topic, qos, nullptr);
  dds_delete_qos(qos);
  if (writer < 0) {
    return std::unexpected(std::string("creating the ros_discovery_info writer failed: ") +
                           dds_strretcode(writer));
  }
  auto participant_gid = gid_of(participant);
  if (!participant_gid) return std::unexpected(participant_gid.error());
  std::vector<rmw_dds_common_msg_dds__Gid_> writer_gids;
  for (const dds_entity_t w : writers) {
    if (w == 0) continue;
    auto g = gid_of(w);
    if (!g) return std::unexpected(g.error());
    writer_gids.push_back(*g);
  }
  rmw_dds_common_msg_dds__NodeEntitiesInfo_ node{};
  copy_bounded(node.node_namespace, sizeof node.node_namespace, kRosNodeNamespace);
  copy_bounded(node.node_name, sizeof node.node_name, kRosNodeName);
  node.writer_gid_seq._buffer = writer_gids.data();
  node.writer_gid_seq._length = static_cast<std::uint32_t>(writer_gids.size());
  node.writer_gid_seq._maximum = node.writer_gid_seq._length;
  node.writer_gid_seq._release = false;
  rmw_dds_common_msg_dds__ParticipantEntitiesInfo_ info{};
  info.gid = *participant_gid;
  info.node_entities_info_seq._buffer = &node;
  info.node_entities_info_seq._length = 1;
  info.node_entities_info_seq._maximum = 1;
  info.node_entities_info_seq._release = false;
  const dds_return_t rc = dds_write(writer, &info);
  if (rc < 0) {
    return std::unexpected(std::string("writing ros_discovery_info failed: ") + dds_strretcode(rc));
  }
  return writer;
}

}  // namespace liod::publish::detail
