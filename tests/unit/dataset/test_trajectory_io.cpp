#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "liod/dataset/trajectory_io.hpp"

namespace liod::dataset {
namespace {

namespace fs = std::filesystem;

const fs::path kTrajectories = fs::path(LIOD_REAL_DATA_DIR) / "trajectories";

/// A fresh directory per test, removed at the end.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() /
            ("liod_trajio_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  fs::path write(const std::string& name, const std::string& text) const {
    const fs::path p = path_ / name;
    std::ofstream(p) << text;
    return p;
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

#define SKIP_WITHOUT_REAL_DATA()                                            \
  do {                                                                      \
    if (!fs::is_directory(kTrajectories)) {                                 \
      GTEST_SKIP() << "no real trajectories at " << kTrajectories.string(); \
    }                                                                       \
  } while (false)

TrajectoryReadOptions strict_options() {
  TrajectoryReadOptions options;
  options.duplicate_stamps = DuplicateStamps::kReject;
  return options;
}

double path_length(const Trajectory& t) {
  double length_m = 0.0;
  for (std::size_t i = 1; i < t.size(); ++i) length_m += (t[i].p - t[i - 1].p).norm();
  return length_m;
}

// ---------------------------------------------------------------- time strings

TEST(ParseSeconds, ExactDecimalWithoutDouble) {
  // 1403715273.26214 is not representable in a double to the ns; the exact parse must hit it.
  EXPECT_EQ(parse_seconds_to_ns("1403715273.26214").value(), 1403715273262140000);
  EXPECT_EQ(parse_seconds_to_ns("1311868229.5760").value(), 1311868229576000000);
  EXPECT_EQ(parse_seconds_to_ns("0").value(), 0);
  EXPECT_EQ(parse_seconds_to_ns("12").value(), 12 * kNsPerSecond);
  EXPECT_EQ(parse_seconds_to_ns(".5").value(), 500000000);
  EXPECT_EQ(parse_seconds_to_ns("-0.5").value(), -500000000);
  EXPECT_EQ(parse_seconds_to_ns("+3.000000001").value(), 3000000001);
  EXPECT_EQ(parse_seconds_to_ns("9223372036.854775807").value(), INT64_MAX);
}

TEST(ParseSeconds, ScientificNotationAsInKittiTimes) {
  EXPECT_EQ(parse_seconds_to_ns("1.037359e-01").value(), 103735900);
  EXPECT_EQ(parse_seconds_to_ns("4.705816e+02").value(), 470581600000);
  EXPECT_EQ(parse_seconds_to_ns("0.000000e+00").value(), 0);
  EXPECT_EQ(parse_seconds_to_ns("5E-9").value(), 5);
  EXPECT_EQ(parse_seconds_to_ns("1e-12").value(), 0);
}

TEST(ParseSeconds, RoundsBelowOneNanosecond) {
  EXPECT_EQ(parse_seconds_to_ns("1.0000000004").value(), 1000000000);
  EXPECT_EQ(parse_seconds_to_ns("1.0000000005").value(), 1000000001);
  EXPECT_EQ(parse_seconds_to_ns("-1.0000000006").value(), -1000000001);
}

TEST(ParseSeconds, RejectsGarbageAndOverflow) {
  for (const char* bad : {"", "abc", "1.2.3", "1e", "1e+", "12s", "--1", ".", "0x10", "nan", "inf",
                          "1 2", "9223372037", "1e30"}) {
    const auto r = parse_seconds_to_ns(bad);
    EXPECT_FALSE(r.has_value()) << "'" << bad << "' parsed as " << r.value_or(0);
    if (!r) {
      EXPECT_NE(r.error().find(std::string("'") + bad + "'"), std::string::npos) << r.error();
    }
  }
}

TEST(FormatSeconds, NineDecimalsExact) {
  EXPECT_EQ(format_ns_as_seconds(1403715273262140000), "1403715273.262140000");
  EXPECT_EQ(format_ns_as_seconds(0), "0.000000000");
  EXPECT_EQ(format_ns_as_seconds(1), "0.000000001");
  EXPECT_EQ(format_ns_as_seconds(-1500000000), "-1.500000000");
  EXPECT_EQ(format_ns_as_seconds(INT64_MIN), "-9223372036.854775808");
}

TEST(FormatSeconds, ParseOfFormatIsIdentity) {
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<StampNs> dist(-4'000'000'000'000'000'000, INT64_MAX);
  for (int i = 0; i < 2000; ++i) {
    const StampNs t = dist(rng);
    EXPECT_EQ(parse_seconds_to_ns(format_ns_as_seconds(t)).value(), t);
  }
}

// ---------------------------------------------------------------- TUM

TEST(Tum, WriteReadRoundTrip) {
  TempDir dir;
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> pos(-500.0, 500.0);
  std::normal_distribution<double> n01;
  Trajectory poses;
  StampNs t = 1403715273262140000;
  for (int i = 0; i < 200; ++i) {
    t += 1 + static_cast<StampNs>(rng() % 100'000'000);
    const Eigen::Quaterniond q =
        Eigen::Quaterniond(n01(rng), n01(rng), n01(rng), n01(rng)).normalized();
    poses.push_back({t, q, Eigen::Vector3d(pos(rng), pos(rng), pos(rng))});
  }
  const fs::path file = dir.path() / "traj.tum";
  ASSERT_TRUE(write_tum(file, poses).has_value());
  const auto back = read_tum(file);
  ASSERT_TRUE(back.has_value()) << back.error();
  ASSERT_EQ(back->size(), poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    EXPECT_EQ((*back)[i].stamp_ns, poses[i].stamp_ns);
    EXPECT_LT(((*back)[i].p - poses[i].p).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT((*back)[i].q.angularDistance(poses[i].q), 1e-8);
    EXPECT_NEAR((*back)[i].q.norm(), 1.0, 1e-12);
  }
}

TEST(Tum, SkipsCommentsAndBlankLinesAndNormalisesQuaternions) {
  TempDir dir;
  const fs::path file = dir.write("a.txt",
                                  "# header\n\n  # indented comment\n"
                                  "1.5 1 2 3 0 0 0 2\r\n"
                                  "\t2.25\t4 5 6  0 0 3 0 \n");
  const auto r = read_tum(file);
  ASSERT_TRUE(r.has_value()) << r.error();
  ASSERT_EQ(r->size(), 2u);
  EXPECT_EQ((*r)[0].stamp_ns, 1500000000);
  EXPECT_EQ((*r)[1].stamp_ns, 2250000000);
  EXPECT_EQ((*r)[0].p, Eigen::Vector3d(1, 2, 3));
  EXPECT_NEAR((*r)[0].q.w(), 1.0, 1e-15);
  EXPECT_NEAR((*r)[1].q.z(), 1.0, 1e-15);  // qx qy qz qw order: this is qz
}

TEST(Tum, MalformedInputNamesFileAndLine) {
  TempDir dir;
  struct Case {
    std::string text;
    std::string expect_in_error;
  };
  const std::vector<Case> cases = {
      {"# c\n1 0 0 0 0 0 0 1\n2 0 0 0 0 0 1\n", ":3: expected 8 fields"},
      {"1 0 0 0 0 0 0 1 9\n", ":1: expected 8 fields"},
      {"1 0 0 0 0 0 0 1\n2 0 zero 0 0 0 0 1\n", ":2: field 3 'zero'"},
      {"1 0 0 0 0 0 0 1\n2 0 1.5e 0 0 0 0 1\n", ":2: field 3"},
      {"1 0 0 nan 0 0 0 1\n", ":1: field 4"},
      {"x1 0 0 0 0 0 0 1\n", ":1: invalid time 'x1'"},
      {"1 0 0 0 0 0 0 0\n", ":1: zero-length quaternion"},
      {"1 0 0 0 0 0 0 1\n3 0 0 0 0 0 0 1\n2 0 0 0 0 0 0 1\n",
       ":3: time 2.000000000 s goes backwards"},
  };
  for (const Case& c : cases) {
    const fs::path file = dir.write("bad.txt", c.text);
    const auto r = read_tum(file);
    ASSERT_FALSE(r.has_value()) << c.text;
    EXPECT_NE(r.error().find(file.string()), std::string::npos) << r.error();
    EXPECT_NE(r.error().find(c.expect_in_error), std::string::npos) << r.error();
  }
}

TEST(Tum, DuplicateStampsPolicy) {
  TempDir dir;
  const fs::path file = dir.write("dup.txt",
                                  "1 0 0 0 0 0 0 1\n2 1 0 0 0 0 0 1\n2 9 0 0 0 0 0 1\n"
                                  "3 2 0 0 0 0 0 1\n");
  const auto keep = read_tum(file);
  ASSERT_TRUE(keep.has_value()) << keep.error();
  ASSERT_EQ(keep->size(), 3u);
  EXPECT_EQ((*keep)[1].p.x(), 1.0);  // the first of the two is kept
  const auto reject = read_tum(file, strict_options());
  ASSERT_FALSE(reject.has_value());
  EXPECT_NE(reject.error().find(":3: "), std::string::npos) << reject.error();
}

TEST(Tum, StreamingWriterWritesWhatWriteTumWrites) {
  TempDir dir;
  Trajectory poses;
  for (int i = 0; i < 50; ++i) {
    poses.push_back({1000000000LL * i + 7,
                     Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d::UnitZ())),
                     Eigen::Vector3d(0.5 * i, -0.25 * i, 1.0)});
  }
  ASSERT_TRUE(write_tum(dir.path() / "a.tum", poses).has_value());
  auto w = TumWriter::open(dir.path() / "b.tum");
  ASSERT_TRUE(w.has_value()) << w.error();
  for (const StampedPose& p : poses) w->write(p);
  EXPECT_EQ(w->count(), poses.size());
  ASSERT_TRUE(w->close().has_value());
  auto slurp = [](const fs::path& f) {
    std::ifstream in(f);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  EXPECT_EQ(slurp(dir.path() / "b.tum"), slurp(dir.path() / "a.tum"));
  const auto back = read_tum(dir.path() / "b.tum");
  ASSERT_TRUE(back.has_value()) << back.error();
  EXPECT_EQ(back->size(), poses.size());
  EXPECT_FALSE(w->close().has_value());  // closed once only
}

TEST(Tum, StreamingWriterReportsAFullDisk) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  auto w = TumWriter::open("/dev/full");
  ASSERT_TRUE(w.has_value()) << w.error();
  for (int i = 0; i < 2000; ++i) w->write({i + 1, Eigen::Quaterniond::Identity(), {}});
  const auto c = w->close();
  ASSERT_FALSE(c.has_value());
  EXPECT_NE(c.error().find("/dev/full"), std::string::npos);
}

TEST(Tum, MissingFileAndUnwritablePath) {
  const auto r = read_tum("/nonexistent/dir/traj.txt");
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().find("/nonexistent/dir/traj.txt"), std::string::npos);
  const Trajectory poses(3);
  const auto w = write_tum("/nonexistent/dir/out.txt", poses);
  ASSERT_FALSE(w.has_value());
  EXPECT_NE(w.error().find("/nonexistent/dir/out.txt"), std::string::npos);
}

// ---------------------------------------------------------------- KITTI

TEST(Kitti, DefaultTenHertzAndRowMajorLayout) {
  TempDir dir;
  const fs::path file = dir.write("p.txt",
                                  "1 0 0 0 0 1 0 0 0 0 1 0\n"
                                  "0 -1 0 1.5 1 0 0 2.5 0 0 1 3.5\n");
  const auto r = read_kitti(file);
  ASSERT_TRUE(r.has_value()) << r.error();
  ASSERT_EQ(r->size(), 2u);
  EXPECT_EQ((*r)[0].stamp_ns, 0);
  EXPECT_EQ((*r)[1].stamp_ns, 100'000'000);
  EXPECT_EQ((*r)[1].p, Eigen::Vector3d(1.5, 2.5, 3.5));
  // Rows (0 -1 0), (1 0 0), (0 0 1): +90 deg about z.
  const Eigen::Quaterniond expected(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  EXPECT_LT((*r)[1].q.angularDistance(expected), 1e-12);
}

TEST(Kitti, MalformedInput) {
  TempDir dir;
  const std::string good = "1 0 0 0 0 1 0 0 0 0 1 0\n";
  {
    const fs::path f = dir.write("a.txt", good + "1 0 0 0 0 1 0 0 0 0 1\n");
    const auto r = read_kitti(f);
    ASSERT_FALSE(r.has_value());
    EXPECT_NE(r.error().find(f.string() + ":2: expected 12 fields"), std::string::npos)
        << r.error();
  }
  {
    const fs::path f = dir.write("b.txt", good + "1 0 0 0 0 1 0 0 0 0 1 0x\n");
    const auto r = read_kitti(f);
    ASSERT_FALSE(r.has_value());
    EXPECT_NE(r.error().find(":2: field 12 '0x'"), std::string::npos) << r.error();
  }
  {
    const fs::path f = dir.write("c.txt", good + "2 0 0 0 0 1 0 0 0 0 1 0\n");
    const auto r = read_kitti(f);
    ASSERT_FALSE(r.has_value());
    EXPECT_NE(r.error().find(":2: the 3x3 block is not a rotation"), std::string::npos)
        << r.error();
  }
  {
    const fs::path f = dir.write("d.txt", good + good);
    const fs::path times = dir.write("d_times.txt", "0.0\n0.1\n0.2\n");
    const auto r = read_kitti(f, times);
    ASSERT_FALSE(r.has_value());
    EXPECT_NE(r.error().find("3 times but"), std::string::npos) << r.error();
    const fs::path short_times = dir.write("e_times.txt", "0.0\n");
    const auto r2 = read_kitti(f, short_times);
    ASSERT_FALSE(r2.has_value());
    EXPECT_NE(r2.error().find(":2: pose 2 has no time"), std::string::npos) << r2.error();
    const fs::path backwards = dir.write("f_times.txt", "0.5\n0.1\n");
    const auto r3 = read_kitti(f, backwards);
    ASSERT_FALSE(r3.has_value());
    EXPECT_NE(r3.error().find(backwards.string() + ":2: time"), std::string::npos) << r3.error();
  }
}

TEST(Kitti, CameraToBodyConvention) {
  // Body axes in camera coordinates: forward = +z_cam, left = -x_cam, up = -y_cam.
  const Eigen::Matrix3d R_cam_body = kitti_R_cam_body();
  EXPECT_EQ(R_cam_body * Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitZ());
  EXPECT_EQ(R_cam_body * Eigen::Vector3d::UnitY(), -Eigen::Vector3d::UnitX());
  EXPECT_EQ(R_cam_body * Eigen::Vector3d::UnitZ(), -Eigen::Vector3d::UnitY());
  EXPECT_NEAR(R_cam_body.determinant(), 1.0, 1e-15);

  // The camera drives 2 m forward and turns left by 0.3 rad (a rotation about up = -y_cam).
  StampedPose T_cam0_cam;
  T_cam0_cam.p = Eigen::Vector3d(0.0, 0.0, 2.0);
  T_cam0_cam.q = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, -Eigen::Vector3d::UnitY()));
  const StampedPose T_world_body = kitti_camera_to_body(T_cam0_cam);
  EXPECT_LT((T_world_body.p - Eigen::Vector3d(2.0, 0.0, 0.0)).norm(), 1e-15);
  const Eigen::Quaterniond yaw_left(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  EXPECT_LT(T_world_body.q.angularDistance(yaw_left), 1e-12);
}

// ---------------------------------------------------------------- EuRoC

TEST(Euroc, ReadsCsvWithHeaderExtraColumnsAndSpaces) {
  TempDir dir;
  const fs::path file = dir.write(
      "gt.csv",
      "#timestamp [ns], p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
      "q_RS_z [], v_RS_R_x [m s^-1]\n"
      "1403715523912143104,0.5,-1.25, 2,0,0,0,1, 0.1\n"
      "1403715523917143040, 0.6 ,-1.25,2,2,0,0,0,0.1,7,8\n");
  const auto r = read_euroc_csv(file);
  ASSERT_TRUE(r.has_value()) << r.error();
  ASSERT_EQ(r->size(), 2u);
  EXPECT_EQ((*r)[0].stamp_ns, 1403715523912143104);
  EXPECT_EQ((*r)[0].p, Eigen::Vector3d(0.5, -1.25, 2.0));
  EXPECT_NEAR((*r)[0].q.z(), 1.0, 1e-15);  // w x y z order: (0,0,0,1) is qz
  EXPECT_NEAR((*r)[1].q.w(), 1.0, 1e-15);
  EXPECT_EQ(detect_trajectory_format(file).value(), TrajectoryFormat::kEuroc);
  EXPECT_EQ(read_trajectory(file, "auto")->size(), 2u);
}

TEST(Euroc, MalformedInput) {
  TempDir dir;
  const auto few = read_euroc_csv(dir.write("a.csv", "#h\n1,2,3,4,5,6,7\n"));
  ASSERT_FALSE(few.has_value());
  EXPECT_NE(few.error().find(":2: expected at least 8"), std::string::npos) << few.error();
  const auto bad_stamp = read_euroc_csv(dir.write("b.csv", "1.5,0,0,0,1,0,0,0\n"));
  ASSERT_FALSE(bad_stamp.has_value());
  EXPECT_NE(bad_stamp.error().find(":1: field 1 '1.5'"), std::string::npos) << bad_stamp.error();
  const auto backwards = read_euroc_csv(dir.write("c.csv", "10,0,0,0,1,0,0,0\n5,0,0,0,1,0,0,0\n"));
  ASSERT_FALSE(backwards.has_value());
  EXPECT_NE(backwards.error().find(":2: time"), std::string::npos) << backwards.error();
}

// ---------------------------------------------------------------- format selection

TEST(ReadTrajectory, FormatNamesAndDetection) {
  TempDir dir;
  const fs::path tum = dir.write("t.txt", "# x\n1 0 0 0 0 0 0 1\n");
  const fs::path kitti = dir.write("k.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n");
  const fs::path odd = dir.write("o.txt", "1 2 3\n");
  EXPECT_EQ(detect_trajectory_format(tum).value(), TrajectoryFormat::kTum);
  EXPECT_EQ(detect_trajectory_format(kitti).value(), TrajectoryFormat::kKitti);
  EXPECT_FALSE(detect_trajectory_format(odd).has_value());
  EXPECT_FALSE(detect_trajectory_format(dir.write("empty.txt", "# only\n")).has_value());
  EXPECT_EQ(read_trajectory(tum, "tum")->size(), 1u);
  EXPECT_EQ(read_trajectory(kitti, "auto")->size(), 1u);
  EXPECT_FALSE(read_trajectory(kitti, "tum").has_value());  // 12 fields are not TUM
  const auto unknown = read_trajectory(tum, "ply");
  ASSERT_FALSE(unknown.has_value());
  EXPECT_NE(unknown.error().find("'ply'"), std::string::npos);
}

// ---------------------------------------------------------------- real files

TEST(RealTrajectories, Kitti00WithTimes) {
  SKIP_WITHOUT_REAL_DATA();
  const auto r =
      read_kitti(kTrajectories / "KITTI_00_gt.txt", kTrajectories / "KITTI_00_gt_times.txt");
  ASSERT_TRUE(r.has_value()) << r.error();
  ASSERT_EQ(r->size(), 4541u);
  EXPECT_EQ(r->front().stamp_ns, 0);
  EXPECT_EQ((*r)[1].stamp_ns, 103735900);
  EXPECT_EQ(r->back().stamp_ns, 470581600000);
  EXPECT_LT(r->front().p.norm(), 1e-9);
  // Sequence 00 is ~3.7 km of driving; the car moves forward (+z of the camera) at first.
  EXPECT_GT(path_length(*r), 3000.0);
  EXPECT_LT(path_length(*r), 4500.0);
  EXPECT_GT((*r)[10].p.z(), 5.0);

  // The same file through read_trajectory("auto") finds KITTI_00_gt_times.txt beside it.
  const auto automatic = read_trajectory(kTrajectories / "KITTI_00_gt.txt", "auto");
  ASSERT_TRUE(automatic.has_value()) << automatic.error();
  EXPECT_EQ(automatic->back().stamp_ns, 470581600000);
}

TEST(RealTrajectories, Kitti00BodyFrameIsZUp) {
  SKIP_WITHOUT_REAL_DATA();
  const auto cam = read_kitti(kTrajectories / "KITTI_00_gt.txt");
  const auto body = read_kitti(kTrajectories / "KITTI_00_gt.txt", {}, KittiFrame::kBodyZUp);
  ASSERT_TRUE(cam.has_value() && body.has_value());
  ASSERT_EQ(body->size(), 4541u);
  EXPECT_EQ(body->back().stamp_ns, 4540 * kKittiDefaultPeriodNs);
  // Driving forward: body x grows, the height stays within a few metres of the 3.7 km loop.
  EXPECT_GT((*body)[10].p.x(), 5.0);
  double max_abs_height_m = 0.0;
  for (const StampedPose& pose : *body)
    max_abs_height_m = std::max(max_abs_height_m, std::abs(pose.p.z()));
  EXPECT_LT(max_abs_height_m, 30.0);
  EXPECT_NEAR(path_length(*body), path_length(*cam), 1e-6);
  // The body's up axis stays close to world up (a car does not roll over).
  for (std::size_t i = 0; i < body->size(); i += 100) {
    EXPECT_GT(((*body)[i].q * Eigen::Vector3d::UnitZ()).z(), 0.95) << i;
  }
}

TEST(RealTrajectories, EurocV101InTumFormat) {
  SKIP_WITHOUT_REAL_DATA();
  const auto r = read_tum(kTrajectories / "V101_gt.txt");
  ASSERT_TRUE(r.has_value()) << r.error();
  EXPECT_EQ(r->size(), 2895u);  // 2896 lines, one of them the header
  EXPECT_EQ(r->front().stamp_ns, 1403715273262140000);
  EXPECT_EQ(r->back().stamp_ns, 1403715417962140000);
  for (const StampedPose& pose : *r) EXPECT_NEAR(pose.q.norm(), 1.0, 1e-12);
  EXPECT_EQ(detect_trajectory_format(kTrajectories / "V101_gt.txt").value(),
            TrajectoryFormat::kTum);
}

TEST(RealTrajectories, TumRgbdFreiburg1Xyz) {
  SKIP_WITHOUT_REAL_DATA();
  const auto r = read_tum(kTrajectories / "freiburg1_xyz-groundtruth.txt");
  ASSERT_TRUE(r.has_value()) << r.error();
  EXPECT_EQ(r->size(), 3000u);
  EXPECT_EQ(r->front().stamp_ns, 1305031098665900000);
}

TEST(RealTrajectories, TumRgbdFreiburg2DeskHasOneRepeatedStamp) {
  SKIP_WITHOUT_REAL_DATA();
  const fs::path file = kTrajectories / "fr2_desk_groundtruth.txt";
  const auto r = read_tum(file);
  ASSERT_TRUE(r.has_value()) << r.error();
  EXPECT_EQ(r->size(), 20956u);  // 20957 data lines, one stamp repeated
  EXPECT_EQ(r->front().stamp_ns, 1311868163869700000);
  const auto strict = read_tum(file, strict_options());
  ASSERT_FALSE(strict.has_value());
  EXPECT_NE(strict.error().find(file.string() + ":10863: "), std::string::npos) << strict.error();
}

}  // namespace
}  // namespace liod::dataset
