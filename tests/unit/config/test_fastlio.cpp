// FAST-LIO2 configuration files read as liod configurations (fastlio.hpp, config/FASTLIO.md):
// the keys and values of FAST-LIO2's own config/*.yaml (tests/data/fastlio, our own files),
// every mapped key asserted, the exact warnings, the errors of a broken file with file and line,
// and the import round trip.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "liod/config/config.hpp"
#include "liod/config/fastlio.hpp"

namespace {

using liod::config::ConfigFormat;
using liod::config::LoadedConfig;
using ::testing::AllOf;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

const std::string kData = LIOD_SOURCE_DIR "/tests/data/fastlio/";

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

/// `text` with the first `from` replaced by `to` (built anew: GCC 12's -Wrestrict misfires on
/// std::string::replace at -O3).
std::string replaced(const std::string& text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at == std::string::npos) return text;
  return text.substr(0, at) + to + text.substr(at + from.size());
}

LoadedConfig load(const std::string& name, const std::vector<std::string>& sets = {}) {
  auto loaded = liod::config::load_config_file_with_warnings(kData + name, sets);
  EXPECT_TRUE(loaded.has_value()) << (loaded ? "" : loaded.error().to_string());
  return loaded ? *loaded : LoadedConfig{};
}

LoadedConfig parse(const std::string& text, const std::vector<std::string>& sets = {}) {
  auto loaded = liod::config::parse_config_with_warnings(text, "f.yaml", sets);
  EXPECT_TRUE(loaded.has_value()) << (loaded ? "" : loaded.error().to_string());
  return loaded ? *loaded : LoadedConfig{};
}

std::string parse_error(const std::string& text) {
  auto loaded = liod::config::parse_config_with_warnings(text, "f.yaml");
  EXPECT_FALSE(loaded.has_value()) << text;
  return loaded ? std::string{} : loaded.error().to_string();
}

/// Each warning up to its key's value: "<file>:<line>: <key>" (what the tests pin exactly).
std::vector<std::string> heads(const LoadedConfig& loaded, const std::string& name) {
  std::vector<std::string> out;
  for (const std::string& w : loaded.warnings) {
    std::string head = w.substr(w.find(name));
    head = head.substr(0, head.find(" = "));
    out.push_back(head);
  }
  return out;
}

// The warnings every one of FAST-LIO2's sample files gives (topics, and the sample values
// liod does differently).
TEST(FastLio, Ouster64MapsEveryKeyAndWarnsForTheRest) {
  const LoadedConfig l = load("ouster64.yaml");
  EXPECT_EQ(l.format, ConfigFormat::kFastLio2);
  const auto& o = l.config.odometry;
  EXPECT_EQ(l.config.lidar.model, "auto");
  EXPECT_TRUE(l.config.lidar.extrinsic_from_metadata);  // identity in the file: the metadata's
  EXPECT_EQ(o.preprocess.blind, 4.0);
  EXPECT_EQ(o.imu.acc_cov, 0.1);
  EXPECT_EQ(o.imu.gyr_cov, 0.1);
  EXPECT_EQ(o.imu.b_acc_cov, 1e-4);
  EXPECT_EQ(o.imu.b_gyr_cov, 1e-4);
  EXPECT_EQ(o.map.det_range, 150.0);
  EXPECT_FALSE(o.extrinsic.extrinsic_est_en);
  EXPECT_EQ(o.extrinsic.extrinsic_T, Eigen::Vector3d::Zero());
  EXPECT_EQ(o.extrinsic.extrinsic_R, Eigen::Matrix3d::Identity());
  EXPECT_EQ(o.extrinsic.time_offset, 0.0);
  EXPECT_FALSE(std::signbit(o.extrinsic.time_offset));  // +0, printed as 0
  EXPECT_TRUE(l.config.publish.dds.publish_cloud);
  EXPECT_TRUE(l.config.publish.dds.publish_cloud_body);  // scan_bodyframe_pub_en: true
  EXPECT_FALSE(l.config.publish.dds.publish_path);       // path_en: false
  EXPECT_THAT(heads(l, "ouster64.yaml"),
              ElementsAre("ouster64.yaml:3: common.lid_topic", "ouster64.yaml:4: common.imu_topic",
                          "ouster64.yaml:9: preprocess.lidar_type",
                          "ouster64.yaml:11: preprocess.timestamp_unit",
                          "ouster64.yaml:19: mapping.fov_degree",
                          "ouster64.yaml:22: mapping.extrinsic_T / extrinsic_R: the identity; for "
                          "an Ouster liod takes the extrinsic from lidar.metadata "
                          "(imu_to_sensor_transform, lidar.extrinsic_from_metadata: true); set "
                          "lidar.extrinsic_from_metadata: false to use the file's",
                          "ouster64.yaml:30: publish.dense_publish_en",
                          "ouster64.yaml:34: pcd_save.pcd_save_en"));
  EXPECT_THAT(l.warnings[0], HasSubstr("set lidar.port"));
  EXPECT_THAT(l.warnings[2],
              AllOf(HasSubstr("lidar_type = 3, scan_line = 64"), HasSubstr("set lidar.metadata")));
  EXPECT_THAT(l.keys_to_set, ElementsAre("lidar.port", "lidar.metadata"));
}

TEST(FastLio, VelodyneMapsEveryKeyAndAsksForTheImu) {
  const LoadedConfig l = load("velodyne.yaml");
  const auto& o = l.config.odometry;
  EXPECT_EQ(l.config.lidar.model, "auto");  // 32 lines: VLP-32C or HDL-32E, from the packets
  EXPECT_EQ(o.preprocess.blind, 2.0);
  EXPECT_EQ(o.imu.acc_cov, 0.1);
  EXPECT_EQ(o.imu.gyr_cov, 0.1);
  EXPECT_EQ(o.imu.b_acc_cov, 1e-4);
  EXPECT_EQ(o.imu.b_gyr_cov, 1e-4);
  EXPECT_EQ(o.map.det_range, 100.0);
  EXPECT_FALSE(o.extrinsic.extrinsic_est_en);
  EXPECT_EQ(o.extrinsic.extrinsic_T, Eigen::Vector3d(0, 0, 0.28));
  EXPECT_EQ(o.extrinsic.extrinsic_R, Eigen::Matrix3d::Identity());
  EXPECT_EQ(o.extrinsic.time_offset, 0.0);
  EXPECT_TRUE(l.config.publish.dds.publish_cloud);
  EXPECT_TRUE(l.config.publish.dds.publish_cloud_body);  // scan_bodyframe_pub_en: true
  EXPECT_FALSE(l.config.publish.dds.publish_path);       // path_en: false
  EXPECT_THAT(
      heads(l, "velodyne.yaml"),
      ElementsAre(
          "velodyne.yaml:3: common.lid_topic", "velodyne.yaml:4: common.imu_topic",
          "velodyne.yaml:9: preprocess.lidar_type", "velodyne.yaml:11: preprocess.scan_rate",
          "velodyne.yaml:12: preprocess.timestamp_unit", "velodyne.yaml:20: mapping.fov_degree",
          "velodyne.yaml:31: publish.dense_publish_en", "velodyne.yaml:35: pcd_save.pcd_save_en"));
  EXPECT_THAT(l.warnings[1], HasSubstr("a Velodyne has no built-in IMU: set imu.source"));
  EXPECT_THAT(l.warnings[2], HasSubstr("VLP-32C from an HDL-32E"));
  EXPECT_THAT(l.keys_to_set, ElementsAre("lidar.port", "imu.source", "lidar.model"));
  // 16 lines are a VLP-16, named.
  const std::string text =
      replaced(slurp(kData + "velodyne.yaml"), "scan_line: 32", "scan_line: 16");
  EXPECT_EQ(parse(text).config.lidar.model, "VLP-16");
}

TEST(FastLio, Mid360MapsEveryKey) {
  const LoadedConfig l = load("mid360.yaml");
  const auto& o = l.config.odometry;
  EXPECT_EQ(l.config.lidar.model, "Mid-360");
  EXPECT_EQ(o.preprocess.blind, 0.5);
  EXPECT_EQ(o.imu.acc_cov, 0.1);
  EXPECT_EQ(o.imu.gyr_cov, 0.1);
  EXPECT_EQ(o.imu.b_acc_cov, 1e-4);
  EXPECT_EQ(o.imu.b_gyr_cov, 1e-4);
  EXPECT_EQ(o.map.det_range, 100.0);
  EXPECT_FALSE(o.extrinsic.extrinsic_est_en);
  EXPECT_EQ(o.extrinsic.extrinsic_T, Eigen::Vector3d(-0.011, -0.02329, 0.04412));
  EXPECT_EQ(o.extrinsic.extrinsic_R, Eigen::Matrix3d::Identity());
  EXPECT_TRUE(l.config.publish.dds.publish_cloud);
  EXPECT_TRUE(l.config.publish.dds.publish_cloud_body);  // scan_bodyframe_pub_en: true
  EXPECT_FALSE(l.config.publish.dds.publish_path);       // path_en: false
  EXPECT_THAT(
      heads(l, "mid360.yaml"),
      ElementsAre("mid360.yaml:3: common.lid_topic", "mid360.yaml:4: common.imu_topic",
                  "mid360.yaml:18: mapping.fov_degree", "mid360.yaml:29: publish.dense_publish_en",
                  "mid360.yaml:33: pcd_save.pcd_save_en"));
  EXPECT_THAT(l.keys_to_set, ElementsAre("lidar.port"));
}

TEST(FastLio, AviaIsALidarLiodDoesNotDecode) {
  const std::string error = parse_error(slurp(kData + "avia.yaml"));
  EXPECT_THAT(error, AllOf(HasSubstr("f.yaml:10: preprocess.lidar_type = 1, scan_line = 6: a "
                                     "Livox with 6 lines is an Avia or a Horizon"),
                           HasSubstr("Mid-360 only")));
  // Its det_range 450 with liod's cube_side_length 1000 is the constraint's error too.
  EXPECT_THAT(error, HasSubstr("mapping.det_range = 450"));
}

TEST(FastLio, Ros2LayoutAndLaunchParameters) {
  const LoadedConfig l = load("ros2_mid360.yaml");
  EXPECT_EQ(l.format, ConfigFormat::kFastLio2);
  EXPECT_TRUE(l.config.publish.dds.publish_path);  // path_en: true
  const auto& o = l.config.odometry;
  EXPECT_EQ(l.config.lidar.model, "Mid-360");
  EXPECT_EQ(o.preprocess.point_filter_num, 3);
  EXPECT_EQ(o.update.max_iteration, 3);
  EXPECT_EQ(o.preprocess.filter_size_surf, 0.5);
  EXPECT_EQ(o.map.filter_size_map, 0.5);
  EXPECT_EQ(o.map.cube_side_length, 1000.0);
  EXPECT_EQ(o.extrinsic.extrinsic_T, Eigen::Vector3d(-0.011, -0.02329, 0.04412));
  EXPECT_THAT(
      heads(l, "ros2_mid360.yaml"),
      ElementsAre("ros2_mid360.yaml:15: common.lid_topic", "ros2_mid360.yaml:16: common.imu_topic",
                  "ros2_mid360.yaml:24: preprocess.timestamp_unit",
                  "ros2_mid360.yaml:25: preprocess.scan_rate",
                  "ros2_mid360.yaml:32: mapping.fov_degree",
                  "ros2_mid360.yaml:45: publish.dense_publish_en",
                  "ros2_mid360.yaml:49: pcd_save.pcd_save_en"));
  // A ROS 1 file with the launch file's parameters at the top level reads them alike.
  const LoadedConfig ros1 = parse(slurp(kData + "ouster64.yaml") +
                                  "point_filter_num: 4\nmax_iteration: 5\nfilter_size_surf: 0.4\n"
                                  "filter_size_map: 0.3\ncube_side_length: 800\n"
                                  "feature_extract_enable: true\nruntime_pos_log_enable: false\n");
  EXPECT_EQ(ros1.config.odometry.preprocess.point_filter_num, 4);
  EXPECT_EQ(ros1.config.odometry.update.max_iteration, 5);
  EXPECT_EQ(ros1.config.odometry.preprocess.filter_size_surf, 0.4);
  EXPECT_EQ(ros1.config.odometry.map.filter_size_map, 0.3);
  EXPECT_EQ(ros1.config.odometry.map.cube_side_length, 800.0);
  EXPECT_THAT(ros1.warnings.back(), HasSubstr("feature_extract_enable = true: liod extracts no"));
}

TEST(FastLio, TimeOffsetFlipsItsSign) {
  // FAST-LIO2 subtracts it from the IMU stamps (IMU minus LiDAR clock); liod's is LiDAR minus IMU.
  const LoadedConfig l = parse("common:\n  time_offset_lidar_to_imu: 0.05\n");
  EXPECT_EQ(l.config.odometry.extrinsic.time_offset, -0.05);
  EXPECT_THAT(l.warnings, ::testing::IsEmpty());
  EXPECT_THAT(parse_error("common:\n  time_offset_lidar_to_imu: 2.5\n"),
              AllOf(HasSubstr("f.yaml:2: common.time_offset_lidar_to_imu = 2.5: as liod's "
                              "mapping.time_offset = -2.5 (the sign flipped): out of range"),
                    HasSubstr("-1 <= value <= 1")));
}

TEST(FastLio, OusterCalibrationInTheFileReplacesTheMetadatas) {
  const std::string text =
      replaced(slurp(kData + "ouster64.yaml"), "[ 0.0, 0.0, 0.0 ]", "[ 0.01, 0.0, 0.03 ]");
  const LoadedConfig l = parse(text);
  EXPECT_FALSE(l.config.lidar.extrinsic_from_metadata);
  EXPECT_EQ(l.config.odometry.extrinsic.extrinsic_T, Eigen::Vector3d(0.01, 0, 0.03));
  EXPECT_THAT(l.warnings, testing::Contains(HasSubstr("f.yaml:22: mapping.extrinsic_T / "
                                                      "extrinsic_R: liod uses this calibration")));
  // A liod key in the file wins over what the import derives, and is no longer "to set".
  const LoadedConfig own = parse(text +
                                 "lidar:\n  extrinsic_from_metadata: true\n  metadata: m.json\n"
                                 "  model: OS1-64\n");
  EXPECT_TRUE(own.config.lidar.extrinsic_from_metadata);
  EXPECT_EQ(own.config.lidar.metadata, "m.json");
  EXPECT_EQ(own.config.lidar.model, "OS1-64");
  EXPECT_THAT(own.keys_to_set, ElementsAre("lidar.port"));
  EXPECT_THAT(own.warnings, testing::Not(testing::Contains(HasSubstr("lidar.model auto"))));
}

TEST(FastLio, SetOverridesApplyOnTop) {
  const LoadedConfig l =
      load("mid360.yaml", {"mapping.acc_cov=0.3", "lidar.port=56302", "preprocess.blind=1"});
  EXPECT_EQ(l.config.odometry.imu.acc_cov, 0.3);
  EXPECT_EQ(l.config.lidar.port, 56302);
  EXPECT_EQ(l.config.odometry.preprocess.blind, 1.0);
  EXPECT_THAT(l.override_keys, ElementsAre("mapping.acc_cov", "lidar.port", "preprocess.blind"));
}

TEST(FastLio, BrokenFilesAreErrorsWithFileAndLine) {
  EXPECT_THAT(parse_error("preprocess:\n  lidar_type: 7\n"),
              AllOf(HasSubstr("f.yaml:2: preprocess.lidar_type = 7: not a FAST-LIO2 LiDAR type"),
                    HasSubstr("1 (Livox Mid-360), 2 (Velodyne), 3 (Ouster)")));
  EXPECT_THAT(parse_error("preprocess:\n  lidar_type: 4\n"),
              HasSubstr("f.yaml:2: preprocess.lidar_type = 4: MARSIM"));
  EXPECT_THAT(
      parse_error("preprocess:\n  lidar_type: three\n"),
      HasSubstr("f.yaml:2: preprocess.lidar_type = three: wrong type, expected an integer"));
  EXPECT_THAT(parse_error("preprocess:\n  lidar_type: 2\n  scan_line: 64\n"),
              HasSubstr("f.yaml:3: preprocess.lidar_type = 2, scan_line = 64: a Velodyne with 64 "
                        "lines"));
  EXPECT_THAT(parse_error("preprocess:\n  lidar_type: 3\n  scan_line: 48\n"),
              HasSubstr("f.yaml:3: preprocess.lidar_type = 3, scan_line = 48: an Ouster has 16"));
  EXPECT_THAT(parse_error("preprocess:\n  lidar_type: 3\n  timestamp_unit: 5\n"),
              AllOf(HasSubstr("f.yaml:3: preprocess.timestamp_unit = 5: out of range"),
                    HasSubstr("0 <= value <= 3")));
  EXPECT_THAT(parse_error("common:\n  lid_topic: /x\nmapping:\n  extrinsic_R: [1, 0, 0, 0, 1, 0, "
                          "0, 0, 2]\n"),
              AllOf(HasSubstr("f.yaml:4: mapping.extrinsic_R = [1, 0, 0, 0, 1, 0, 0, 0, 2]: not "
                              "a rotation"),
                    HasSubstr("det = 2")));
  EXPECT_THAT(parse_error("common:\n  lid_topic: /x\nmapping:\n  acc_cov: abc\n"),
              HasSubstr("f.yaml:4: mapping.acc_cov = abc: wrong type, expected a number"));
  EXPECT_THAT(parse_error("common:\n  lid_topic: /x\npoint_filter_num: -2\n"),
              HasSubstr("f.yaml:3: point_filter_num (liod preprocess.point_filter_num) = -2: out "
                        "of range"));
  EXPECT_THAT(parse_error("common:\n  lid_topic: /x\n  time_sync_en: maybe\n"),
              HasSubstr("f.yaml:3: common.time_sync_en = maybe: wrong type, expected true or "
                        "false"));
  EXPECT_THAT(parse_error("common:\n  lid_topic: /x\n  lid_topics: /y\n"),
              AllOf(HasSubstr("f.yaml:3: common.lid_topics = /y: unknown key: neither a FAST-LIO2 "
                              "key liod reads"),
                    HasSubstr("config/FASTLIO.md")));
  EXPECT_THAT(parse_error("common:\n  lid_topic: /x\n  lid_topic: /y\n"),
              HasSubstr("f.yaml:3: common.lid_topic = /y: duplicate key (first given on line 2)"));
}

TEST(FastLio, LiodFilesAreNotFastLio) {
  auto shipped = liod::config::load_config_file_with_warnings(LIOD_SOURCE_DIR "/config/liod.yaml");
  ASSERT_TRUE(shipped.has_value()) << shipped.error().to_string();
  EXPECT_EQ(shipped->format, ConfigFormat::kLiod);
  EXPECT_THAT(shipped->warnings, ::testing::IsEmpty());
  // A top-level launch parameter alone does not make a FAST-LIO2 file: liod's suggestion stays.
  EXPECT_THAT(parse_error("filter_size_surf: 0.3\n"),
              HasSubstr("did you mean preprocess.filter_size_surf?"));
}

// liod-config import's text loads as a liod file, without warnings, to the same configuration.
TEST(FastLio, ImportRoundTripsToTheSameConfiguration) {
  for (const std::string name :
       {"ouster64.yaml", "velodyne.yaml", "mid360.yaml", "ros2_mid360.yaml"}) {
    SCOPED_TRACE(name);
    for (const std::vector<std::string>& sets :
         {std::vector<std::string>{},
          std::vector<std::string>{"lidar.port=7000", "update.knn=7"}}) {
      const LoadedConfig l = load(name, sets);
      const std::string text = liod::config::print_imported_config(l, name);
      EXPECT_THAT(text, StartsWith("# liod configuration written by liod-config import"));
      auto again = liod::config::parse_config_with_warnings(text, "imported.yaml");
      ASSERT_TRUE(again.has_value()) << again.error().to_string() << "\n" << text;
      EXPECT_EQ(again->format, ConfigFormat::kLiod);
      EXPECT_THAT(again->warnings, ::testing::IsEmpty());
      EXPECT_EQ(liod::config::print_config(again->config), liod::config::print_config(l.config));
      EXPECT_THAT(text, HasSubstr("# from FAST-LIO2 mapping.acc_cov\n  acc_cov: 0.1\n"));
      if (!sets.empty()) {
        EXPECT_THAT(text, HasSubstr("# --set\n  port: 7000\n"));
      }
    }
  }
  const std::string ouster = liod::config::print_imported_config(load("ouster64.yaml"), "o");
  EXPECT_THAT(ouster, AllOf(HasSubstr("  # metadata: \"\"\n"), HasSubstr("  model: auto\n"),
                            HasSubstr("To set before running liod (commented out below): "
                                      "lidar.port, lidar.metadata.")));
  EXPECT_THAT(ouster, Not(HasSubstr("  metadata:")));
}

// config/FASTLIO.md has a row for every FAST-LIO2 key liod knows, naming the liod key it sets.
TEST(FastLio, MappingTableDocumentsEveryKey) {
  const std::string doc = slurp(LIOD_SOURCE_DIR "/config/FASTLIO.md");
  ASSERT_FALSE(doc.empty());
  for (const auto& key : liod::config::fastlio_keys()) {
    std::string row = "| `";
    row.append(key.key).append("` |");
    const auto at = doc.find(row);
    ASSERT_NE(at, std::string::npos) << "config/FASTLIO.md lacks the row " << row;
    const std::string line = doc.substr(at, doc.find('\n', at) - at);
    if (!key.liod.empty()) {
      std::string quoted = "`";
      quoted.append(key.liod).append("`");
      EXPECT_THAT(line, HasSubstr(quoted)) << line;
    }
  }
}

}  // namespace
