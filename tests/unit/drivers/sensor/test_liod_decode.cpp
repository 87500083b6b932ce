// liod-decode run as a process on the real captures: sweep counts against PROVENANCE.txt, the
// PCD files read back with liod_dataset, and the error messages.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "liod/dataset/imu_csv.hpp"
#include "liod/dataset/pcd.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kOuster = std::string(LIOD_REAL_DATA_DIR) + "/ouster-sdk/tests/pcaps/";
const std::string kMrpt = std::string(LIOD_REAL_DATA_DIR) + "/mrpt/modules/mrpt_data/tests/";

#define REQUIRE_REAL(path) \
  if (!fs::exists(path)) GTEST_SKIP() << "real capture absent: " << (path)

struct Result {
  int status = -1;
  std::string output;  ///< stdout and stderr
};

Result decode(const std::string& args) {
  const std::string command = std::string(LIOD_DECODE_EXE) + " " + args + " 2>&1";
  Result r;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return r;
  char buf[4096];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof(buf), pipe)) > 0) r.output.append(buf, n);
  const int raw = pclose(pipe);
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  return r;
}

fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::path(testing::TempDir()) / ("liod_decode_" + name);
  fs::remove_all(dir);
  return dir;
}

json summary(const fs::path& dir) {
  std::ifstream in(dir / "summary.json");
  return json::parse(in, nullptr, /*allow_exceptions=*/false);
}

std::string quoted(const std::string& s) {
  return "'" + s + "'";
}

TEST(LiodDecode, OusterLegacyCaptureOneFrame) {
  const std::string pcap = kOuster + "OS-1-64_1024x10_fw20.pcap";
  REQUIRE_REAL(pcap);
  const fs::path out = fresh_dir("ouster_legacy");
  const Result r = decode("--input " + quoted(pcap) + " --metadata " +
                          quoted(kOuster + "OS-1-64_sensor_config_reduced.json") +
                          " --sensor OS1-64 --quiet --out " + quoted(out.string()));
  ASSERT_EQ(r.status, 0) << r.output;
  const json s = summary(out);
  ASSERT_FALSE(s.is_discarded());
  // PROVENANCE: LEGACY 64 x 12608 B (frame 189) + 11 IMU packets; ouster-sdk: 1 frame.
  EXPECT_EQ(s["sweeps"], 1);
  EXPECT_EQ(s["complete_sweeps"], 1);
  EXPECT_EQ(s["lidar_packets"], 64);
  EXPECT_EQ(s["imu_packets"], 11);
  EXPECT_EQ(s["malformed"], 0);
  EXPECT_EQ(s["dropped"], 0);
  EXPECT_EQ(s["packets_used"], 75);
  EXPECT_EQ(s["sweep_list"][0]["frame_id"], 189);
  EXPECT_EQ(s["stream"]["ouster.lost_columns"], 0);

  auto scan = liod::dataset::read_pcd(out / "sweep_000000.pcd");
  ASSERT_TRUE(scan.has_value()) << scan.error();
  EXPECT_EQ(scan->points.size(), s["points_per_sweep"][0].get<std::size_t>());
  EXPECT_GT(scan->points.size(), 10000u);
  const auto span_ns = s["sweep_list"][0]["end_ns"].get<std::int64_t>() -
                       s["sweep_list"][0]["start_ns"].get<std::int64_t>();
  std::uint16_t max_ring = 0;
  for (const liod::LidarPoint& p : scan->points) {
    EXPECT_LE(static_cast<std::int64_t>(p.offset_ns), span_ns);
    max_ring = std::max(max_ring, p.ring);
    EXPECT_LT(std::hypot(p.x, p.y, p.z), 200.0F);
  }
  EXPECT_LT(max_ring, 64);
  EXPECT_GT(max_ring, 32);  // the rings of a 64-beam sensor, not of one beam

  auto imu = liod::dataset::read_imu_csv(out / "imu.csv");
  ASSERT_TRUE(imu.has_value()) << imu.error();
  EXPECT_EQ(imu->size(), 11u);
}

TEST(LiodDecode, OusterMovingCaptureThreeFrames) {
  const std::string pcap = kOuster + "OS-1-128_v2.3.0_1024x10_lb_n3.pcap";
  REQUIRE_REAL(pcap);
  const fs::path out = fresh_dir("ouster_lb_n3");
  const Result r = decode("--input " + quoted(pcap) + " --metadata " +
                          quoted(kOuster + "OS-1-128_v2.3.0_1024x10.json") +
                          " --sensor OS-1-128 --quiet --out " + quoted(out.string()));
  ASSERT_EQ(r.status, 0) << r.output;
  const json s = summary(out);
  EXPECT_EQ(s["sweeps"], 3);  // PROVENANCE: 3 complete frames 1795-1797
  EXPECT_EQ(s["complete_sweeps"], 3);
  EXPECT_EQ(s["imu_packets"], 30);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(s["sweep_list"][i]["frame_id"], 1795 + i);
    EXPECT_TRUE(fs::exists(out / s["sweep_list"][i]["file"].get<std::string>()));
  }
}

TEST(LiodDecode, Vlp16CaptureSweepsAndCompleteOnly) {
  const std::string pcap = kMrpt + "sample_velodyne_vlp16_gps.pcap";
  REQUIRE_REAL(pcap);
  const fs::path out = fresh_dir("vlp16");
  const Result r =
      decode("--input " + quoted(pcap) + " --sensor VLP-16 --quiet --out " + quoted(out.string()));
  ASSERT_EQ(r.status, 0) << r.output;
  const json s = summary(out);
  // mrpt: 4 scans at the 4 azimuth wraps (PROVENANCE); the tail after the last wrap is flushed.
  EXPECT_EQ(s["sweeps"], 5);
  EXPECT_EQ(s["complete_sweeps"], 3);
  EXPECT_EQ(s["lidar_packets"], 293);
  EXPECT_EQ(s["stream"]["velodyne.position_packets"], 57);
  EXPECT_EQ(s["malformed"], 0);
  for (int i = 0; i < 5; ++i) {
    auto scan = liod::dataset::read_pcd(out / s["sweep_list"][i]["file"].get<std::string>());
    ASSERT_TRUE(scan.has_value()) << scan.error();
    EXPECT_EQ(scan->points.size(), s["points_per_sweep"][i].get<std::size_t>());
    for (const liod::LidarPoint& p : scan->points) {
      ASSERT_LT(p.ring, 16);
      ASSERT_LT(p.offset_ns, 110'000'000u);  // 600 rpm: a sweep lasts ~100 ms
    }
  }
  EXPECT_FALSE(fs::exists(out / "imu.csv"));  // no IMU in a VLP-16

  const fs::path complete = fresh_dir("vlp16_complete");
  const Result rc = decode("--input " + quoted(pcap) + " --sensor VLP-16 --complete-only --quiet " +
                           "--out " + quoted(complete.string()));
  ASSERT_EQ(rc.status, 0) << rc.output;
  const json sc = summary(complete);
  EXPECT_EQ(sc["sweeps"], 3);
  EXPECT_EQ(sc["partial_sweeps_skipped"], 2);
  EXPECT_EQ(sc["points_per_sweep"][0], s["points_per_sweep"][1]);
}

#ifdef LIOD_HAVE_HESAI
TEST(LiodDecode, PandarXT32MatchesNebulasReferenceCount) {
  const std::string hesai = std::string(LIOD_REAL_DATA_DIR) + "/nebula/src/nebula_hesai/";
  const std::string truth = hesai + "nebula_hesai/test_resources/decoder_ground_truth/xt32/";
  const std::string pcap = truth + "1673400677802009732/1673400677802009732_0_extracted.pcap";
  REQUIRE_REAL(pcap);
  const fs::path out = fresh_dir("xt32");
  const Result r = decode("--input " + quoted(pcap) + " --sensor PandarXT32 --calibration " +
                          quoted(hesai + "nebula_hesai_decoders/calibration/PandarXT32.csv") +
                          " --quiet --out " + quoted(out.string()));
  ASSERT_EQ(r.status, 0) << r.output;
  const json s = summary(out);
  EXPECT_EQ(s["malformed"], 0);
  EXPECT_EQ(s["vendor"], "Hesai");
  // nebula's reference cloud is the message 0.3 s after the bag's start: sweep 3 at 10 Hz.
  auto ref = liod::dataset::read_pcd(truth + "1673400678101968885.pcd");
  ASSERT_TRUE(ref.has_value()) << ref.error();
  ASSERT_GT(s["sweeps"].get<int>(), 3);
  EXPECT_EQ(s["points_per_sweep"][3].get<std::size_t>(), ref->points.size());
  auto ours = liod::dataset::read_pcd(out / "sweep_000003.pcd");
  ASSERT_TRUE(ours.has_value()) << ours.error();
  ASSERT_EQ(ours->points.size(), ref->points.size());
  for (std::size_t i = 0; i < ours->points.size(); ++i) {
    ASSERT_NEAR(ours->points[i].x, ref->points[i].x, 1e-3);
    ASSERT_NEAR(ours->points[i].z, ref->points[i].z, 1e-3);
    ASSERT_LT(ours->points[i].ring, 32);
  }
}
#endif

TEST(LiodDecode, WrongPortWarnsAndListsWhatWasSeen) {
  const std::string pcap = kMrpt + "sample_velodyne_vlp16_gps.pcap";
  REQUIRE_REAL(pcap);
  const fs::path out = fresh_dir("vlp16_port");
  const Result r = decode("--input " + quoted(pcap) + " --sensor VLP-16 --port 2369 --out " +
                          quoted(out.string()));
  EXPECT_EQ(r.status, 3) << r.output;  // no sweep decoded
  EXPECT_NE(r.output.find("no lidar packets on port 2369"), std::string::npos) << r.output;
  const json s = summary(out);
  EXPECT_EQ(s["sweeps"], 0);
  EXPECT_EQ(s["other_ports"]["2368"], 293);
}

TEST(LiodDecode, NoSweepExitsNonZeroNamingTheDominantDropReason) {
  const std::string hesai = std::string(LIOD_REAL_DATA_DIR) +
                            "/nebula/src/nebula_hesai/nebula_hesai/test_resources/"
                            "decoder_ground_truth/xt32/1673400677802009732/"
                            "1673400677802009732_0_extracted.pcap";
  REQUIRE_REAL(hesai);
  const fs::path out = fresh_dir("no_sweep");
  // Hesai XT32 packets (1080 bytes) on the Velodyne port: every one has the wrong size.
  const Result r =
      decode("--input " + quoted(hesai) + " --sensor VLP-16 --quiet --out " + quoted(out.string()));
  EXPECT_EQ(r.status, 3) << r.output;
  EXPECT_NE(r.output.find("no sweep decoded"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("wrong_size"), std::string::npos) << r.output;
  const json s = summary(out);
  ASSERT_FALSE(s.is_discarded());
  EXPECT_EQ(s["sweeps"], 0);
  EXPECT_GT(s["drops"]["wrong_size"].get<int>(), 0);
  EXPECT_EQ(s["drops"]["wrong_size"], s["malformed"]);
  EXPECT_EQ(s["drops"]["wrong_product"], 0);
}

TEST(LiodDecode, AutoModelFromOusterMetadataOfAnotherBeamCount) {
  // Before: OS1-32 metadata with the default model was refused ("pixels_per_column 32 does not
  // match sensor OS1-64"); now the metadata decides, and summary.json says why.
  const std::string base = kOuster + "OS-1-32-G_v2.1.1_1024x10";
  REQUIRE_REAL(base + ".pcap");
  const fs::path out = fresh_dir("auto_os1_32");
  const Result r = decode("--input " + quoted(base + ".pcap") + " --metadata " +
                          quoted(base + ".json") + " --out " + quoted(out.string()));
  ASSERT_EQ(r.status, 0) << r.output;
  const json s = summary(out);
  EXPECT_EQ(s["sensor"], "OS1-32");
  EXPECT_NE(s["detection"].get<std::string>().find("prod_line 'OS-1-32-G'"), std::string::npos)
      << s["detection"];
  EXPECT_GT(s["sweeps"].get<int>(), 0);

  const fs::path vel = fresh_dir("auto_hdl32");
  const Result h = decode("--input " + quoted(kMrpt + "sample_velodyne_hdl32.pcap") +
                          " --sensor auto --out " + quoted(vel.string()));
  ASSERT_EQ(h.status, 0) << h.output;
  EXPECT_NE(h.output.find("lidar.model auto: HDL-32E"), std::string::npos) << h.output;
  EXPECT_EQ(summary(vel)["sensor"], "HDL-32E");
}

TEST(LiodDecode, ClearErrors) {
  const fs::path out = fresh_dir("errors");
  const Result missing =
      decode("--input /no/such/rec.pcap --sensor VLP-16 --out " + quoted(out.string()));
  EXPECT_EQ(missing.status, 1);
  EXPECT_NE(missing.output.find("/no/such/rec.pcap"), std::string::npos) << missing.output;

  const Result unknown = decode("--input x.pcap --sensor VLP-64 --out " + quoted(out.string()));
  EXPECT_EQ(unknown.status, 2);
  EXPECT_NE(unknown.output.find("VLP-64"), std::string::npos);
  EXPECT_NE(unknown.output.find("OS1-64"), std::string::npos) << unknown.output;
  EXPECT_NE(unknown.output.find("HDL-32E"), std::string::npos);

  const Result no_out = decode("--input x.pcap --sensor VLP-16");
  EXPECT_EQ(no_out.status, 2);
  EXPECT_NE(no_out.output.find("--out"), std::string::npos) << no_out.output;

  const Result wrong_kind =
      decode("--input x.pcap --sensor VLP-16 --metadata m.json --out " + quoted(out.string()));
  EXPECT_EQ(wrong_kind.status, 2);
  EXPECT_NE(wrong_kind.output.find("--metadata is for Ouster"), std::string::npos);

  const std::string pcap = kOuster + "OS-1-64_1024x10_fw20.pcap";
  REQUIRE_REAL(pcap);
  const std::string bad_meta = std::string(LIOD_REAL_DATA_DIR) +
                               "/ouster-sdk/tests/metadata/malformed/"
                               "incorrect_nbeam_angles_legacy_113.json";
  const Result bad = decode("--input " + quoted(pcap) + " --metadata " + quoted(bad_meta) +
                            " --sensor OS1-64 --out " + quoted(out.string()));
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(bad.output.find("incorrect_nbeam_angles_legacy_113.json"), std::string::npos)
      << bad.output;
  EXPECT_NE(bad.output.find("beam_altitude_angles"), std::string::npos) << bad.output;

  const Result mismatch = decode("--input " + quoted(pcap) + " --metadata " +
                                 quoted(kOuster + "OS-1-64_sensor_config_reduced.json") +
                                 " --sensor OS0-128 --out " + quoted(out.string()));
  EXPECT_EQ(mismatch.status, 1);
  EXPECT_NE(mismatch.output.find("pixels_per_column 64"), std::string::npos) << mismatch.output;

  const Result help = decode("--help");
  EXPECT_EQ(help.status, 0);
  EXPECT_NE(help.output.find("Known models"), std::string::npos);
}

}  // namespace
