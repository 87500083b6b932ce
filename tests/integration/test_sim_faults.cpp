// liod-sim's recording faults, end to end: for each wire format a clean and a faulted recording
// of the same seed; the point clouds lose exactly the points of the lost packets (ground truth
// lidar_lost_packets.csv), the pcap decoded by liod's own drivers has exactly the points kept,
// the IMU dropout windows are empty in imu.csv, the IMU packets and the candump / Xbus logs, the
// host receive stamps carry the recorded delays, the extrinsic hint is off by the configured
// angle and distance, and bad values are refused with the reason.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "integration/process_helpers.hpp"
#include "integration/sim_recordings.hpp"
#include "liod/dataset/imu_csv.hpp"
#include "liod/dataset/recording.hpp"
#include "liod/drivers/can/candump.hpp"
#include "liod/drivers/io/pcap_reader.hpp"
#include "liod/drivers/sensor/lidar_stream.hpp"

namespace fs = std::filesystem;

namespace {

using liod::StampNs;
using liod::test_support::slurp;
namespace sensor = liod::drivers::sensor;

constexpr const char* kFaults =
    " --packet-loss 0.05 --packet-loss-burst 3 --lidar-outage 1.2,0.15 --imu-dropout 0.6,0.3"
    " --imu-delay 0.015 --imu-jitter 0.001 --extrinsic-error 1.5,0.03";
constexpr StampNs kStart = 1'700'000'000LL * 1'000'000'000LL;  // liod-sim's default start

struct Case {
  const char* name;
  const char* args;
  const char* pcap;
};

/// liod-sim runs (2 s: 0.5 s at rest, 1.5 s of street drive), written once, removed at exit.
using Recordings = liod::test_support::SimRecordings;
const auto* const kRecordings = ::testing::AddGlobalTestEnvironment(new Recordings(
    "liod_sim_faults_", "--scene street --duration 1.5 --rest 0.5 --seed 5 --threads 2"));
using liod::test_support::Collector;
using liod::test_support::simulated_scans;
using liod::test_support::StampedPoint;

nlohmann::json sim_json(const fs::path& dir) {
  std::ifstream f(dir / "sim.json");
  return nlohmann::json::parse(f);
}

/// The points of `scans` with absolute stamps, sorted by stamp and ring.
std::vector<StampedPoint> flatten(const std::vector<liod::LidarScan>& scans) {
  std::vector<StampedPoint> out = liod::test_support::flatten(scans);
  std::sort(out.begin(), out.end(), [](const StampedPoint& a, const StampedPoint& b) {
    return a.stamp_ns != b.stamp_ns ? a.stamp_ns < b.stamp_ns : a.p.ring < b.p.ring;
  });
  return out;
}

/// lidar_lost_packets.csv: [begin_ns, end_ns) of each lost packet, in packet order.
std::vector<std::pair<StampNs, StampNs>> lost_packets(const fs::path& dir) {
  std::vector<std::pair<StampNs, StampNs>> out;
  std::ifstream f(dir / "lidar_lost_packets.csv");
  std::string line;
  std::getline(f, line);
  EXPECT_EQ(line, "packet,begin_ns,end_ns,cause");
  while (std::getline(f, line)) {
    std::stringstream ss(line);
    std::string packet, begin, end, cause;
    std::getline(ss, packet, ',');
    std::getline(ss, begin, ',');
    std::getline(ss, end, ',');
    std::getline(ss, cause, ',');
    EXPECT_TRUE(cause == "random" || cause == "outage") << line;
    out.emplace_back(std::stoll(begin), std::stoll(end));
  }
  return out;
}

/// The firing time of a point's firing group: the PandarXT32 fires channel b (0 = top, ring
/// 31 - b) 6 us + 1.512 us b after its column starts (past the 50 us column); the other models
/// fire every beam of a group within the group's period.
StampNs group_time(const std::string& name, const StampedPoint& q) {
  if (name != "hesai") return q.stamp_ns;
  return q.stamp_ns - (6000 + 1512 * (31 - static_cast<StampNs>(q.p.ring)));
}

bool in_lost_packet(const std::vector<std::pair<StampNs, StampNs>>& lost, StampNs t) {
  auto it =
      std::upper_bound(lost.begin(), lost.end(), t,
                       [](StampNs v, const std::pair<StampNs, StampNs>& p) { return v < p.first; });
  return it != lost.begin() && t < std::prev(it)->second;
}

class SimFaults : public ::testing::TestWithParam<Case> {
 protected:
  const fs::path& clean() const {
    return Recordings::get(std::string(GetParam().name) + "_clean", GetParam().args);
  }
  const fs::path& faulted() const {
    return Recordings::get(std::string(GetParam().name) + "_faulted",
                           std::string(GetParam().args) + kFaults);
  }
  sensor::SensorSpec spec() const {
    const std::string n = GetParam().name;
    sensor::SensorSpec s;
    if (n == "ouster") {
      s.model = "OS1-64";
      s.metadata_path = (faulted() / "ouster_metadata.json").string();
    } else if (n == "velodyne") {
      s.model = "VLP-16";
    } else if (n == "livox") {
      s.model = "Mid-360";
    } else {
      s.model = "PandarXT32";
      s.calibration_path = (faulted() / "hesai_angle_correction.csv").string();
      s.firetime_path = (faulted() / "hesai_firetime_correction.csv").string();
    }
    return s;
  }
};

TEST_P(SimFaults, PointCloudsLoseExactlyTheLostPacketsPoints) {
  const std::vector<StampedPoint> a = flatten(simulated_scans(clean()));
  const std::vector<StampedPoint> b = flatten(simulated_scans(faulted()));
  const auto lost = lost_packets(faulted());
  ASSERT_FALSE(lost.empty());
  std::vector<StampedPoint> expected;
  for (const StampedPoint& q : a) {
    if (!in_lost_packet(lost, group_time(GetParam().name, q))) expected.push_back(q);
  }
  ASSERT_LT(expected.size(), a.size());
  ASSERT_EQ(b.size(), expected.size());
  for (std::size_t i = 0; i < b.size(); ++i) {
    ASSERT_EQ(b[i].stamp_ns, expected[i].stamp_ns) << "point " << i;
    ASSERT_EQ(b[i].p.ring, expected[i].p.ring) << "point " << i;
    ASSERT_EQ(b[i].p.x, expected[i].p.x) << "point " << i;
  }
  // Nothing inside the outage [1.2, 1.35) s.
  for (const StampedPoint& q : b) {
    ASSERT_FALSE(q.stamp_ns >= kStart + 1'200'000'000LL && q.stamp_ns < kStart + 1'350'000'000LL);
  }
  const nlohmann::json j = sim_json(faulted())["faults"]["lidar_packet_loss"];
  EXPECT_EQ(j["lost_random"].get<std::size_t>() + j["lost_outage"].get<std::size_t>(), lost.size());
  EXPECT_EQ(j["lost_points"].get<std::size_t>(), a.size() - b.size());
  EXPECT_GT(j["lost_outage"].get<std::size_t>(), 0U);
  std::printf("%s: %zu lost packets, %zu of %zu points lost\n", GetParam().name, lost.size(),
              a.size() - b.size(), a.size());
}

TEST_P(SimFaults, PcapHoldsExactlyThePointsKept) {
  auto stream = sensor::make_lidar_stream(spec());
  ASSERT_TRUE(stream) << stream.error();
  liod::drivers::io::PcapFilter filter;
  filter.destination_ports = (*stream)->ports().all();
  auto reader = liod::drivers::io::PcapReader::open((faulted() / GetParam().pcap).string(), filter);
  ASSERT_TRUE(reader) << reader.error();
  Collector got;
  liod::drivers::io::UdpDatagram d;
  while (reader->next(d) == liod::drivers::io::ReadStatus::kDatagram) (*stream)->push(d, got);
  (*stream)->flush(got);
  EXPECT_EQ((*stream)->counters().malformed, 0U);
  const std::vector<StampedPoint> a = flatten(got.sweeps);
  const std::vector<StampedPoint> b = flatten(simulated_scans(faulted()));
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_NEAR(static_cast<double>(a[i].stamp_ns - b[i].stamp_ns), 0.0, 500.0) << "point " << i;
    ASSERT_EQ(a[i].p.ring, b[i].p.ring) << "point " << i;
  }
  const nlohmann::json j = sim_json(faulted());
  const auto lost = j["faults"]["lidar_packet_loss"]["lost_random"].get<std::size_t>() +
                    j["faults"]["lidar_packet_loss"]["lost_outage"].get<std::size_t>();
  // The loss grid reaches up to two packets past the last sweep, which no writer sends.
  EXPECT_LE(j["wire"]["lost_packets"].get<std::size_t>(), lost);
  EXPECT_GE(j["wire"]["lost_packets"].get<std::size_t>() + 3, lost);
  // The built-in IMU's packets (Ouster, Livox) are those of imu.csv: none in the dropout.
  auto imu = liod::dataset::read_imu_csv(faulted() / "imu.csv");
  ASSERT_TRUE(imu) << imu.error();
  if (std::string(GetParam().name) == "ouster" || std::string(GetParam().name) == "livox") {
    ASSERT_EQ(got.imu.size(), imu->size());
    for (std::size_t i = 0; i < imu->size(); ++i) {
      ASSERT_EQ(got.imu[i].stamp_ns, (*imu)[i].stamp_ns);
    }
  }
}

TEST_P(SimFaults, ImuDropoutWindowIsEmpty) {
  auto imu = liod::dataset::read_imu_csv(faulted() / "imu.csv");
  auto full = liod::dataset::read_imu_csv(clean() / "imu.csv");
  ASSERT_TRUE(imu && full);
  EXPECT_EQ(imu->size(), full->size() - 60U);  // 0.3 s at 200 Hz
  for (const liod::ImuSample& s : *imu) {
    ASSERT_FALSE(s.stamp_ns >= kStart + 600'000'000LL && s.stamp_ns < kStart + 900'000'000LL);
  }
  const nlohmann::json j = sim_json(faulted())["faults"];
  EXPECT_EQ(j["imu_dropouts"][0]["samples_dropped"], 60);
  EXPECT_EQ(j["imu_samples_written"].get<std::size_t>(), imu->size());
}

INSTANTIATE_TEST_SUITE_P(
    Formats, SimFaults,
    ::testing::Values(
        Case{"ouster", "--lidar OS1-64 --lidar-mode 512x10 --wire ouster", "ouster.pcap"},
        Case{"velodyne", "--lidar VLP-16 --wire velodyne --imu-log candump,xbus", "velodyne.pcap"},
        Case{"livox", "--lidar Mid-360 --wire livox", "livox.pcap"},
        Case{"hesai", "--lidar PandarXT32 --wire hesai", "hesai.pcap"}),
    [](const auto& p) { return std::string(p.param.name); });

const fs::path& velodyne_faulted() {
  return Recordings::get(
      "velodyne_faulted",
      std::string("--lidar VLP-16 --wire velodyne --imu-log candump,xbus") + kFaults);
}

/// imu_delay.csv: the delay of each written sample.
std::vector<StampNs> recorded_delays(const fs::path& dir) {
  std::vector<StampNs> out;
  std::ifstream f(dir / "imu_delay.csv");
  std::string line;
  std::getline(f, line);
  EXPECT_EQ(line, "stamp_ns,host_delay_ns");
  while (std::getline(f, line)) out.push_back(std::stoll(line.substr(line.find(',') + 1)));
  return out;
}

TEST(SimFaultsImuLogs, HostStampsCarryTheDelayAndSkipTheDropout) {
  const fs::path& dir = velodyne_faulted();
  auto imu = liod::dataset::read_imu_csv(dir / "imu.csv");
  ASSERT_TRUE(imu) << imu.error();
  const std::vector<StampNs> delay = recorded_delays(dir);
  ASSERT_EQ(delay.size(), imu->size());
  // The delays: 15 ms + a 1 ms Gaussian (clipped at 3 sigma).
  double sum = 0.0;
  double sum2 = 0.0;
  for (const StampNs d : delay) {
    sum += static_cast<double>(d) * 1e-9;
    sum2 += static_cast<double>(d) * 1e-9 * static_cast<double>(d) * 1e-9;
    ASSERT_GE(d, 12'000'000);
    ASSERT_LE(d, 18'000'000);
  }
  const auto n = static_cast<double>(delay.size());
  const double mean = sum / n;
  const double sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 0.015, 5.0 * 0.001 / std::sqrt(n));
  EXPECT_NEAR(sd, 0.001, 0.25 * 0.001);
  const nlohmann::json j = sim_json(dir)["faults"]["imu_delay"];
  EXPECT_NEAR(j["applied_mean_s"].get<double>(), mean, 1e-9);

  // candump: per sample ARI then ACCS, ARI at the sample time + 0.5 ms + its delay (in us).
  auto reader = liod::drivers::can::CandumpReader::open((dir / "imu.candump").string());
  ASSERT_TRUE(reader) << reader.error();
  liod::drivers::can::CandumpRecord rec;
  std::vector<StampNs> ari;
  for (;;) {
    auto r = reader->next(rec);
    ASSERT_TRUE(r) << r.error();
    if (!*r) break;
    if (((rec.frame.id >> 8) & 0xFFFFU) == 0xF02AU) ari.push_back(rec.frame.stamp_ns);
  }
  ASSERT_EQ(ari.size(), imu->size());
  for (std::size_t i = 0; i < ari.size(); ++i) {
    const StampNs want = ((*imu)[i].stamp_ns + 500'000 + delay[i]) / 1000 * 1000;
    ASSERT_EQ(ari[i], want) << "sample " << i;
  }
  // Xbus receive times: the sample time + 1 ms + its delay.
  std::ifstream times(dir / "imu_xbus_times.csv");
  std::string line;
  std::getline(times, line);
  std::size_t i = 0;
  while (std::getline(times, line)) {
    ASSERT_LT(i, imu->size());
    const StampNs receive = std::stoll(line.substr(line.rfind(',') + 1));
    ASSERT_EQ(receive, (*imu)[i].stamp_ns + 1'000'000 + delay[i]) << "message " << i;
    ++i;
  }
  EXPECT_EQ(i, imu->size());
}

TEST(SimFaultsExtrinsic, HintIsOffByTheConfiguredAngleAndDistance) {
  const fs::path& dir = velodyne_faulted();
  const nlohmann::json j = sim_json(dir);
  const auto t = j["extrinsic"]["translation_m"];
  const auto q = j["extrinsic"]["rotation_wxyz"];
  const Eigen::Vector3d t_true(t[0], t[1], t[2]);
  const Eigen::Matrix3d R_true = Eigen::Quaterniond(q[0].get<double>(), q[1].get<double>(),
                                                    q[2].get<double>(), q[3].get<double>())
                                     .toRotationMatrix();
  std::ifstream f(dir / "extrinsic_hint.set");
  std::string line;
  std::vector<double> T;
  std::vector<double> R;
  auto numbers = [](const std::string& s) {
    std::vector<double> v;
    std::string body = s.substr(s.find('[') + 1);
    std::replace(body.begin(), body.end(), ',', ' ');
    std::replace(body.begin(), body.end(), ']', ' ');
    std::stringstream ss(body);
    for (double x = 0; ss >> x;) v.push_back(x);
    return v;
  };
  while (std::getline(f, line)) {
    if (line.rfind("mapping.extrinsic_T=", 0) == 0) T = numbers(line);
    if (line.rfind("mapping.extrinsic_R=", 0) == 0) R = numbers(line);
  }
  ASSERT_EQ(T.size(), 3U);
  ASSERT_EQ(R.size(), 9U);
  const Eigen::Vector3d t_hint(T[0], T[1], T[2]);
  Eigen::Matrix3d R_hint;
  R_hint << R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8];
  EXPECT_NEAR((t_hint - t_true).norm(), 0.03, 1e-12);
  EXPECT_NEAR(Eigen::AngleAxisd(R_hint * R_true.transpose()).angle() * 180.0 / std::numbers::pi,
              1.5, 1e-9);
  EXPECT_NEAR(j["faults"]["extrinsic"]["angle_deg"].get<double>(), 1.5, 1e-12);

  // liod-replay --set-file feeds the hint's lines to the configuration: a bad one is refused
  // naming the key, a line that is not key=value naming the file and line.
  const fs::path bad = dir / "bad.set";
  std::ofstream(bad) << "# a comment\n\nmapping.extrinsic_T=[0.1, 0.2]\n";
  const std::string log = (dir / "replay.log").string();
  std::string cmd = std::string(LIOD_REPLAY_BIN) + " --config " + LIOD_SOURCE_DIR +
                    "/config/liod.yaml --set-file " + bad.string() + " --input " + dir.string() +
                    " --trajectory " + (dir / "o.tum").string() + " > " + log + " 2>&1";
  EXPECT_EQ(WEXITSTATUS(std::system(cmd.c_str())), 2);
  EXPECT_NE(slurp(log).find("mapping.extrinsic_T"), std::string::npos) << slurp(log);
  std::ofstream(bad) << "mapping.extrinsic_T\n";
  EXPECT_EQ(WEXITSTATUS(std::system(cmd.c_str())), 2);
  EXPECT_NE(slurp(log).find("bad.set:1"), std::string::npos) << slurp(log);
}

TEST(SimFaultsCli, BadValuesAreRefusedWithTheReason) {
  const fs::path dir =
      fs::temp_directory_path() / ("liod_sim_faults_bad_" + std::to_string(::getpid()));
  const std::string log = dir.string() + ".log";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--packet-loss 1.5", "--packet-loss 1.5 is out of range"},
      {"--packet-loss-burst 3", "needs --packet-loss"},
      {"--packet-loss 0.9 --packet-loss-burst 2", "cannot have bursts"},
      {"--lidar-outage 1", "needs START,DURATION pairs"},
      {"--lidar-outage 1,0.5,2", "needs START,DURATION pairs"},
      {"--imu-dropout 50,1", "starts after the recording's end"},
      {"--imu-dropout -1,1", "before the recording's start"},
      {"--imu-dropout 1,0", "DURATION 0 s is out of range"},
      {"--imu-jitter 0.5", "--imu-jitter 0.5 is out of range"},
      {"--extrinsic-error 1", "needs DEG,M"},
      {"--extrinsic-error 1,5", "M 5 is out of range"},
  };
  for (const auto& [args, message] : cases) {
    const std::string cmd = std::string(LIOD_SIM_BIN) + " --out " + dir.string() +
                            " --duration 1 --rest 0.5 --quiet " + args + " > " + log + " 2>&1";
    EXPECT_EQ(WEXITSTATUS(std::system(cmd.c_str())), 2) << args;
    EXPECT_NE(slurp(log).find(message), std::string::npos) << args << ": " << slurp(log);
  }
  fs::remove_all(dir);
  fs::remove(log);
}

}  // namespace
