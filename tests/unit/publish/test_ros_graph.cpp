// liod in the ROS 2 graph: the REP-2011 type hashes against the values ROS 2 generates, and what a
// second participant (as `ros2 node list` / `ros2 topic info -v` would) sees of a DdsPublisher:
// participant USER_DATA enclave, each writer's typehash USER_DATA, and the ros_discovery_info
// sample naming node /liod with exactly its writers' GUIDs.
#include <dds/dds.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "cyclone_reader.hpp"
#include "liod/publish/dds_publisher.hpp"
#include "liod/publish/ros_graph.hpp"
#include "rmw_dds_common.h"

namespace {

using liod::publish::DdsPublisher;
using liod::publish::PublisherConfig;
using liod::publish::ros_type_hash;
using liod::publish::sha256_hex;

constexpr std::uint32_t kDomain = 76;

TEST(Sha256, KnownVectors) {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

// The hashes ROS 2 (Iron/Jazzy) generates for these types: rosidl_generator_c's
// <pkg>/msg/detail/<type>__struct.h (`<pkg>__msg__<Type>__TYPE_HASH`), the same values that the
// share/<pkg>/msg/<Type>.json files list under "type_hashes".
TEST(RosTypeHash, MatchesTheHashesRos2Generates) {
  const std::map<std::string, std::string> known = {
      {"nav_msgs/msg/Odometry",
       "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0"},
      {"tf2_msgs/msg/TFMessage",
       "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"},
      {"sensor_msgs/msg/PointCloud2",
       "RIHS01_9198cabf7da3796ae6fe19c4cb3bdd3525492988c70522628af5daa124bae2b5"},
      {"diagnostic_msgs/msg/DiagnosticArray",
       "RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e"},
      {"rmw_dds_common/msg/ParticipantEntitiesInfo",
       "RIHS01_91a0593bacdcc50ea9bdcf849a938b128412cc1ea821245c663bcd26f83c295e"},
      {"rmw_dds_common/msg/NodeEntitiesInfo",
       "RIHS01_8ffef65ee2d088c63b1e8fcd31e800ba9fc8dbe0ee15ca60d1676de5218087a7"},
      {"rmw_dds_common/msg/Gid",
       "RIHS01_ab6f21cfbb0a6dbb837161e1110c2051a2850ed9f9c53944d7115d9bcebedf71"},
      {"builtin_interfaces/msg/Time",
       "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197"},
      {"geometry_msgs/msg/Point",
       "RIHS01_6963084842a9b04494d6b2941d11444708d892da2f4b09843b9c43f42a7f6881"},
      {"geometry_msgs/msg/Quaternion",
       "RIHS01_8a765f66778c8ff7c8ab94afcc590a2ed5325a1d9a076ffff38fbce36f458684"},
      {"nav_msgs/msg/Path",
       "RIHS01_1957a5bb3cee5da65c4e52e52b65a93df227efce4c20f8458b36e73066ca334b"},
  };
  // geometry_msgs/msg/PoseWithCovarianceStamped (the map pose, /initialpose) has no value here
  // from Iron/Jazzy to compare with (a generated header found from another ROS release differs
  // for PoseWithCovariance too, whose Iron/Jazzy description nav_msgs/Odometry's hash above
  // confirms); it is built from the same verified parts: Header and PoseWithCovariance.
  EXPECT_FALSE(ros_type_hash("geometry_msgs/msg/PoseWithCovarianceStamped").empty());
  for (const auto& [type, hash] : known) EXPECT_EQ(ros_type_hash(type), hash) << type;
  EXPECT_EQ(ros_type_hash("nav_msgs/msg/GridCells"), "");  // not one of liod's: no hash
  // The hashed text, as rosidl writes it (Python json.dumps default separators, no defaults).
  EXPECT_EQ(liod::publish::ros_type_description_json("builtin_interfaces/msg/Time"),
            "{\"type_description\": {\"type_name\": \"builtin_interfaces/msg/Time\", \"fields\": "
            "[{\"name\": \"sec\", \"type\": {\"type_id\": 6, \"capacity\": 0, \"string_capacity\": "
            "0, \"nested_type_name\": \"\"}}, {\"name\": \"nanosec\", \"type\": {\"type_id\": 7, "
            "\"capacity\": 0, \"string_capacity\": 0, \"nested_type_name\": \"\"}}]}, "
            "\"referenced_type_descriptions\": []}");
}

std::string user_data(const dds_qos_t* qos) {
  void* data = nullptr;
  size_t size = 0;
  if (qos == nullptr || !dds_qget_userdata(qos, &data, &size) || data == nullptr) return {};
  std::string s(static_cast<const char*>(data), size);
  dds_free(data);
  return s;
}

template <typename Bytes>
std::string guid_hex(const Bytes& v) {
  std::string s;
  char b[3];
  for (const std::uint8_t x : v) {
    std::snprintf(b, sizeof b, "%02x", x);
    s += b;
  }
  return s;
}

/// Reads a builtin topic (or any reader) until `done` is true of everything read, or time-out.
template <typename Sample, typename F>
bool read_until(dds_entity_t participant, dds_entity_t reader, F&& on_sample,
                const std::function<bool()>& done) {
  const dds_entity_t ws = dds_create_waitset(participant);
  const dds_entity_t cond = dds_create_readcondition(reader, DDS_ANY_STATE);
  dds_waitset_attach(ws, cond, reader);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  bool ok = false;
  for (;;) {
    std::array<void*, 16> samples{};
    std::array<dds_sample_info_t, 16> info{};
    const dds_return_t n = dds_take(reader, samples.data(), info.data(), samples.size(), 16);
    for (int i = 0; i < n; ++i) {
      if (info[i].valid_data) on_sample(*static_cast<const Sample*>(samples[i]));
    }
    if (n > 0) dds_return_loan(reader, samples.data(), n);
    if (done()) {
      ok = true;
      break;
    }
    const auto left = deadline - std::chrono::steady_clock::now();
    if (left <= std::chrono::nanoseconds::zero()) break;
    dds_waitset_wait(ws, nullptr, 0,
                     std::chrono::duration_cast<std::chrono::nanoseconds>(left).count());
  }
  dds_delete(ws);
  return ok;
}

TEST(RosGraph, AnotherParticipantSeesNodeLiodItsEnclaveTypeHashesAndWriterGids) {
  liod::publish::testing::use_loopback_config();
  PublisherConfig c;
  c.domain_id = kDomain;
  c.publish_cloud = true;
  auto pub = DdsPublisher::create(c);
  ASSERT_TRUE(pub) << pub.error();

  const dds_entity_t observer = dds_create_participant(kDomain, nullptr, nullptr);
  ASSERT_GT(observer, 0);
  // ros_discovery_info, as rmw reads it: reliable, transient local.
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, 100'000'000);
  dds_qset_durability(qos, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
  const dds_entity_t topic =
      dds_create_topic(observer, &rmw_dds_common_msg_dds__ParticipantEntitiesInfo__desc,
                       "ros_discovery_info", qos, nullptr);
  const dds_entity_t info_reader = dds_create_reader(observer, topic, qos, nullptr);
  dds_delete_qos(qos);
  ASSERT_GT(info_reader, 0);

  // Other processes' liod participants may share the domain: only ours counts.
  const std::string ours = guid_hex(pub->participant_gid());
  ASSERT_NE(ours, std::string(32, '0'));
  std::string participant_gid;
  std::string node_name, node_namespace;
  std::set<std::string> listed_writers;
  ASSERT_TRUE(read_until<rmw_dds_common_msg_dds__ParticipantEntitiesInfo_>(
      observer, info_reader,
      [&](const rmw_dds_common_msg_dds__ParticipantEntitiesInfo_& s) {
        if (guid_hex(s.gid.data) != ours) return;
        participant_gid = guid_hex(s.gid.data);
        ASSERT_EQ(s.node_entities_info_seq._length, 1U);
        const auto& n = s.node_entities_info_seq._buffer[0];
        node_name = n.node_name;
        node_namespace = n.node_namespace;
        EXPECT_EQ(n.reader_gid_seq._length, 0U);
        for (std::uint32_t i = 0; i < n.writer_gid_seq._length; ++i) {
          listed_writers.insert(guid_hex(n.writer_gid_seq._buffer[i].data));
        }
      },
      [&] { return !participant_gid.empty(); }))
      << "no ros_discovery_info sample";
  EXPECT_EQ(node_name, "liod");
  EXPECT_EQ(node_namespace, "/");

  // DCPSParticipant: liod's participant (the GID above) carries enclave=/;.
  const dds_entity_t participants =
      dds_create_reader(observer, DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, nullptr);
  std::string enclave;
  EXPECT_TRUE(read_until<dds_builtintopic_participant_t>(
      observer, participants,
      [&](const dds_builtintopic_participant_t& p) {
        if (guid_hex(p.key.v) == participant_gid) enclave = user_data(p.qos);
      },
      [&] { return !enclave.empty(); }));
  EXPECT_EQ(enclave, "enclave=/;");

  // DCPSPublication: liod's writers, each with its type's hash; their GUIDs are the listed GIDs.
  const std::map<std::string, std::string> expected_types = {
      {"rt/liod/odometry", "nav_msgs/msg/Odometry"},
      {"rt/liod/odometry_imu", "nav_msgs/msg/Odometry"},
      {"rt/tf", "tf2_msgs/msg/TFMessage"},
      {"rt/tf_static", "tf2_msgs/msg/TFMessage"},
      {"rt/liod/cloud_registered", "sensor_msgs/msg/PointCloud2"},
      {"rt/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"},
      {"ros_discovery_info", "rmw_dds_common/msg/ParticipantEntitiesInfo"}};
  std::map<std::string, std::string> hash_by_topic;
  std::set<std::string> topic_writers;
  const dds_entity_t publications =
      dds_create_reader(observer, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr);
  EXPECT_TRUE(read_until<dds_builtintopic_endpoint_t>(
      observer, publications,
      [&](const dds_builtintopic_endpoint_t& e) {
        if (guid_hex(e.participant_key.v) != participant_gid) return;
        hash_by_topic[e.topic_name] = user_data(e.qos);
        if (std::string(e.topic_name) != "ros_discovery_info") {
          topic_writers.insert(guid_hex(e.key.v));
        }
      },
      [&] { return hash_by_topic.size() == expected_types.size(); }));
  for (const auto& [topic_name, type] : expected_types) {
    EXPECT_EQ(hash_by_topic[topic_name], "typehash=" + ros_type_hash(type) + ";") << topic_name;
  }
  EXPECT_EQ(listed_writers, topic_writers);
  EXPECT_EQ(listed_writers.size(), 6U);
  dds_delete(observer);
}

}  // namespace
