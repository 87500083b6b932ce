// liod-config import and the daemon's --check-config / --print-config on FAST-LIO2 files, run as
// a user runs them: the imported file gives the same effective configuration as the FAST-LIO2
// file itself, the warnings reach stderr, a file liod cannot honour exits 2.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "process_helpers.hpp"

namespace {

using liod::test_support::slurp;
using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Not;
namespace fs = std::filesystem;

const std::string kData = LIOD_SOURCE_DIR "/tests/data/fastlio/";

class LiodConfigTool : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ = fs::temp_directory_path() / ("liod_config_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  /// Exit status of `cmd` (stdout to `out`, stderr to `err`).
  int run(const std::string& cmd, const std::string& out, const std::string& err) {
    const int status =
        std::system((cmd + " > " + (dir_ / out).string() + " 2> " + (dir_ / err).string()).c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  std::string file(const std::string& name) { return slurp(dir_ / name); }

  fs::path dir_;
};

TEST_F(LiodConfigTool, ImportedFileGivesTheSameEffectiveConfiguration) {
  for (const std::string name : {"ouster64", "velodyne", "mid360", "ros2_mid360"}) {
    SCOPED_TRACE(name);
    const std::string source = kData + name + ".yaml";
    const std::string imported = (dir_ / (name + ".liod.yaml")).string();
    ASSERT_EQ(0, run(std::string(LIOD_CONFIG_BIN) + " import " + source + " -o " + imported +
                         " --set update.knn=6",
                     "import.out", "import.err"))
        << file("import.err");
    EXPECT_THAT(file("import.err"),
                AllOf(HasSubstr("warning: " + source + ":"), HasSubstr(": common.lid_topic = "),
                      HasSubstr("wrote " + imported)));
    ASSERT_EQ(
        0, run(std::string(LIOD_BIN) + " --print-config --config " + source + " --set update.knn=6",
               "direct.yaml", "direct.err"))
        << file("direct.err");
    ASSERT_EQ(0, run(std::string(LIOD_BIN) + " --print-config --config " + imported,
                     "via_import.yaml", "via_import.err"))
        << file("via_import.err");
    EXPECT_EQ(file("direct.yaml"), file("via_import.yaml"));
    EXPECT_THAT(file("direct.yaml"), HasSubstr("  knn: 6\n"));
    // The FAST-LIO2 file warns; the imported liod file does not.
    EXPECT_THAT(file("direct.err"),
                AllOf(HasSubstr("read as a FAST-LIO2 configuration"), HasSubstr("warning: ")));
    EXPECT_EQ(file("via_import.err"), "");
  }
  // An existing output is kept unless --force.
  const std::string again = std::string(LIOD_CONFIG_BIN) + " import " + kData + "mid360.yaml -o " +
                            (dir_ / "mid360.liod.yaml").string();
  EXPECT_EQ(1, run(again, "again.out", "again.err"));
  EXPECT_THAT(file("again.err"), HasSubstr("exists (--force overwrites it)"));
  EXPECT_EQ(0, run(again + " --force", "again.out", "again.err")) << file("again.err");
}

TEST_F(LiodConfigTool, CheckConfigAcceptsFastLioFilesAndRefusesWhatLiodCannotHonour) {
  // A Mid-360 needs nothing more: its built-in IMU and ports are liod's defaults.
  EXPECT_EQ(
      0, run(std::string(LIOD_BIN) + " --check-config " + kData + "mid360.yaml", "m.out", "m.err"))
      << file("m.err");
  EXPECT_THAT(file("m.out"), HasSubstr("mid360.yaml: ok"));
  EXPECT_THAT(file("m.err"), AllOf(HasSubstr("mid360.yaml:3: common.lid_topic"),
                                   HasSubstr("mid360.yaml:33: pcd_save.pcd_save_en")));
  // A Velodyne has no built-in IMU: the warning and then the check say to set imu.source.
  EXPECT_EQ(2, run(std::string(LIOD_BIN) + " --check-config " + kData + "velodyne.yaml", "v.out",
                   "v.err"));
  EXPECT_THAT(file("v.err"), AllOf(HasSubstr("a Velodyne has no built-in IMU: set imu.source"),
                                   HasSubstr("has no built-in IMU (use xsens_serial")));
  // An Avia: a LiDAR liod does not decode, with file and line.
  EXPECT_EQ(
      2, run(std::string(LIOD_BIN) + " --check-config " + kData + "avia.yaml", "a.out", "a.err"));
  EXPECT_THAT(file("a.err"), HasSubstr("avia.yaml:10: preprocess.lidar_type = 1, scan_line = 6"));
  EXPECT_EQ(
      2, run(std::string(LIOD_CONFIG_BIN) + " import " + kData + "avia.yaml", "ai.out", "ai.err"));
  EXPECT_THAT(file("ai.err"), HasSubstr("Avia or a Horizon"));
  EXPECT_EQ(file("ai.out"), "");
  // --set still applies on top of a FAST-LIO2 file.
  EXPECT_EQ(0, run(std::string(LIOD_BIN) + " --print-config --config " + kData +
                       "mid360.yaml --set mapping.acc_cov=0.25",
                   "s.yaml", "s.err"));
  EXPECT_THAT(file("s.yaml"), AllOf(HasSubstr("  acc_cov: 0.25\n"), HasSubstr("  model: Mid-360\n"),
                                    Not(HasSubstr("  acc_cov: 0.1\n"))));
}

}  // namespace
