// Runs the liod-eval binary on trajectories written to a temporary directory.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "liod/dataset/trajectory_io.hpp"

namespace {

namespace fs = std::filesystem;

class LiodEvalTool : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("liod_eval_tool_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

  /// Runs liod-eval with `args`; returns the exit code, stdout in out_.
  int run(const std::string& args) {
    const fs::path out = dir_ / "stdout.txt";
    const fs::path err = dir_ / "stderr.txt";
    const std::string cmd =
        std::string(LIOD_EVAL_BINARY) + " " + args + " >" + out.string() + " 2>" + err.string();
    const int status = std::system(cmd.c_str());
    std::ifstream o(out), e(err);
    std::stringstream so, se;
    so << o.rdbuf();
    se << e.rdbuf();
    out_ = so.str();
    err_ = se.str();
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

  std::string last_line() const {
    std::string s = out_;
    while (!s.empty() && s.back() == '\n') s.pop_back();
    const auto nl = s.rfind('\n');
    return nl == std::string::npos ? s : s.substr(nl + 1);
  }

  /// Writes gt (a 60 x 40 m ellipse with height changes) and est = gt with N(0, sigma) noise.
  void write_pair(double sigma_m) {
    std::vector<liod::StampedPose> gt, est;
    std::mt19937 rng(23);
    std::normal_distribution<double> noise(0.0, sigma_m);
    for (int i = 0; i < 3000; ++i) {
      const double t = 0.1 * i;
      liod::StampedPose p;
      p.stamp_ns = 1'600'000'000'000'000'000 + static_cast<liod::StampNs>(i) * 100'000'000;
      p.p = Eigen::Vector3d(60.0 * std::cos(0.02 * t), 40.0 * std::sin(0.02 * t),
                            2.0 * std::sin(0.1 * t));
      p.q = Eigen::AngleAxisd(0.02 * t, Eigen::Vector3d::UnitZ());
      gt.push_back(p);
      p.p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng)) + Eigen::Vector3d(5.0, 0.0, 0.0);
      est.push_back(p);
    }
    ASSERT_TRUE(liod::dataset::write_tum(dir_ / "gt.tum", gt).has_value());
    ASSERT_TRUE(liod::dataset::write_tum(dir_ / "est.tum", est).has_value());
  }

  fs::path dir_;
  std::string out_;
  std::string err_;
};

TEST_F(LiodEvalTool, ReportEndsWithJsonAndWritesPlot) {
  write_pair(0.1);
  const fs::path png = dir_ / "plot.png";
  const fs::path json_file = dir_ / "summary.json";
  ASSERT_EQ(run("--gt " + (dir_ / "gt.tum").string() + " --est " + (dir_ / "est.tum").string() +
                " --gt-format tum --max-dt 0.01 --plot " + png.string() + " --json " +
                json_file.string()),
            0)
      << err_;
  EXPECT_NE(out_.find("ATE"), std::string::npos) << out_;
  const nlohmann::json j = nlohmann::json::parse(last_line(), nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << "last line is not JSON: " << last_line();
  for (const char* key :
       {"ate_rmse_m", "ate_max_m", "ate_mean_m", "rpe_trans_pct", "rpe_rot_deg_per_m", "matched",
        "path_length_m", "final_drift_m", "segment_lengths_m"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["matched"].get<int>(), 3000);
  EXPECT_NEAR(j["ate_rmse_m"].get<double>(), 0.1 * std::sqrt(3.0), 0.01);
  EXPECT_GE(j["ate_max_m"].get<double>(), j["ate_rmse_m"].get<double>());
  EXPECT_GT(j["path_length_m"].get<double>(), 300.0);
  EXPECT_EQ(j["segment_lengths_m"].size(), 8u);

  std::ifstream in(png, std::ios::binary);
  ASSERT_TRUE(in.good()) << png;
  std::array<char, 8> head{};
  in.read(head.data(), head.size());
  EXPECT_EQ(std::string(head.data(), head.size()), std::string("\x89PNG\r\n\x1a\n", 8));
  std::ifstream jf(json_file);
  const nlohmann::json from_file = nlohmann::json::parse(jf, nullptr, false);
  ASSERT_FALSE(from_file.is_discarded());
  EXPECT_EQ(from_file, j);
}

TEST_F(LiodEvalTool, HelpAndBadArgumentsAndMissingFiles) {
  EXPECT_EQ(run("--help"), 0);
  EXPECT_NE(out_.find("usage: liod-eval"), std::string::npos);
  write_pair(0.0);
  const std::string files =
      " --gt " + (dir_ / "gt.tum").string() + " --est " + (dir_ / "est.tum").string();
  EXPECT_EQ(run("--est " + (dir_ / "est.tum").string()), 2);
  EXPECT_NE(err_.find("--gt is required"), std::string::npos) << err_;
  EXPECT_EQ(run(files + " --max-dt abc"), 2);
  EXPECT_NE(err_.find("--max-dt 'abc'"), std::string::npos) << err_;
  EXPECT_EQ(run(files + " --max-dt -1"), 2);
  EXPECT_EQ(run(files + " --gt-format ply"), 2);
  EXPECT_NE(err_.find("'ply'"), std::string::npos) << err_;
  EXPECT_EQ(run(files + " --bogus 1"), 2);
  EXPECT_EQ(
      run("--gt " + (dir_ / "missing.tum").string() + " --est " + (dir_ / "est.tum").string()), 1);
  EXPECT_NE(err_.find("missing.tum"), std::string::npos) << err_;
  std::ofstream(dir_ / "garbage.tum") << "1 2 3\n";
  EXPECT_EQ(run("--gt " + (dir_ / "gt.tum").string() + " --est " + (dir_ / "garbage.tum").string() +
                " --est-format tum"),
            1);
  EXPECT_NE(err_.find("garbage.tum:1:"), std::string::npos) << err_;
}

}  // namespace
