#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>

#include "liod/drivers/ouster/metadata.hpp"

namespace {

using liod::drivers::ouster::load_metadata;
using liod::drivers::ouster::parse_metadata;

const std::string kMetaDir = std::string(LIOD_REAL_DATA_DIR) + "/ouster-sdk/tests/metadata/";
const std::string kPcapDir = std::string(LIOD_REAL_DATA_DIR) + "/ouster-sdk/tests/pcaps/";

struct ValidCase {
  const char* file;
  int beams;    ///< from the file name; 1.12/1.13 16- and 32-beam units report the full 64 table
  int columns;  ///< from lidar_mode
  bool legacy_layout;
};

constexpr ValidCase kValid[] = {
    {"1_12_os1-991913000010-64.json", 64, 1024, false},
    {"1_12_os1-991937000062-16A0_legacy.json", 64, 1024, true},
    {"1_12_os1-991937000062-64_legacy.json", 64, 1024, true},
    {"1_13_os1-991913000010-64.json", 64, 1024, false},
    {"1_13_os1-991937000062-16A0_legacy.json", 64, 1024, true},
    {"1_13_os1-991937000062-32A02_legacy.json", 64, 1024, true},
    {"1_14_6cccd_os-882002000138-128_legacy.json", 128, 1024, true},
    {"1_14_6cccd_os-882002000138-32U0_legacy.json", 32, 1024, true},
    {"1_14_beta_os1-991937000062-16A0_legacy.json", 16, 1024, true},
    {"1_14_beta_os1-991937000062-64_legacy.json", 64, 1024, true},
    {"2_0_0_os1-991913000010-64.json", 64, 1024, false},
    {"2_0_0_os1-992008000494-128_col_win_legacy.json", 128, 2048, true},
    {"2_0_rc2_os-992011000121-32U0_legacy.json", 32, 512, true},
    {"2_1_2_os1-991913000010-64.json", 64, 1024, false},
    {"2_1_2_os1-991913000010-64_legacy.json", 64, 1024, true},
    {"2_2_os-992119000444-128.json", 128, 1024, false},
    {"2_2_os-992119000444-128_legacy.json", 128, 1024, true},
    {"2_3_1_os-992146000760-128.json", 128, 1024, false},
    {"2_3_1_os-992146000760-128_legacy.json", 128, 1024, true},
    {"2_4_0_os-992146000760-128.json", 128, 1024, false},
    {"2_4_0_os-992146000760-128_legacy.json", 128, 1024, true},
    {"2_5_0_os-992146000760-128.json", 128, 1024, false},
    {"2_5_0_os-992146000760-128_legacy.json", 128, 1024, true},
    {"3_0_1_os-122246000293-128.json", 128, 1024, false},
    {"3_0_1_os-122246000293-128_legacy.json", 128, 1024, true},
    {"ouster-studio-reduced-config-v1.json", 64, 2048, true},
    // Malformed per the SDK, but complete for decoding: calibration_status is not needed.
    {"malformed/incomplete_no_calref_nonlegacy.json", 128, 1024, false},
    {"malformed/legacy_with_calibration_status.json", 128, 1024, true},
};

struct BadCase {
  const char* file;
  const char* key;  ///< must appear in the error message
};

constexpr BadCase kBad[] = {
    {"malformed/complete_but_all_zeros_legacy.json", "beam_altitude_angles"},
    {"malformed/garbled_legacy_and_nonlegacy.json", "sensor_info"},
    {"malformed/incomplete_data_format_legacy.json", "data_format.columns_per_frame"},
    {"malformed/incomplete_data_format_nonlegacy.json", "lidar_data_format.pixels_per_column"},
    {"malformed/incomplete_no_sensor_info_nonlegacy.json", "sensor_info"},
    {"malformed/incorrect_nbeam_angles_legacy_113.json", "beam_altitude_angles"},
};

bool have_data() {
  return std::filesystem::exists(kMetaDir);
}

TEST(OusterMetadata, EveryValidSdkFileLoadsWithItsBeamCount) {
  if (!have_data()) GTEST_SKIP() << "no " << kMetaDir;
  for (const ValidCase& c : kValid) {
    SCOPED_TRACE(c.file);
    const auto m = load_metadata(kMetaDir + c.file);
    ASSERT_TRUE(m.has_value()) << m.error();
    EXPECT_EQ(m->pixels_per_column, c.beams);
    EXPECT_EQ(m->beam_altitude_angles_deg.size(), static_cast<std::size_t>(c.beams));
    EXPECT_EQ(m->beam_azimuth_angles_deg.size(), static_cast<std::size_t>(c.beams));
    EXPECT_EQ(m->pixel_shift_by_row.size(), static_cast<std::size_t>(c.beams));
    EXPECT_EQ(m->columns_per_frame, c.columns);
    EXPECT_EQ(m->legacy_layout, c.legacy_layout);
    EXPECT_GT(m->fps, 0.0);
    EXPECT_GT(m->beam_to_lidar_transform(0, 3), 0.0);
    EXPECT_LE(m->column_window[1], c.columns - 1);
  }
}

TEST(OusterMetadata, EveryMalformedFileGivesAnErrorNamingFileAndKey) {
  if (!have_data()) GTEST_SKIP() << "no " << kMetaDir;
  for (const BadCase& c : kBad) {
    SCOPED_TRACE(c.file);
    const auto m = load_metadata(kMetaDir + c.file);
    ASSERT_FALSE(m.has_value());
    EXPECT_NE(m.error().find(c.file), std::string::npos) << m.error();
    EXPECT_NE(m.error().find(c.key), std::string::npos) << m.error();
  }
}

TEST(OusterMetadata, AbsurdPixelShiftIsAnErrorNamingTheKey) {
  // Found by fuzz_ouster_metadata: a shift of 8.9e76 was cast to int (undefined behaviour).
  if (!have_data()) GTEST_SKIP() << "no " << kMetaDir;
  std::ifstream in(kMetaDir + "3_0_1_os-122246000293-128.json");
  nlohmann::json j = nlohmann::json::parse(in);
  j["lidar_data_format"]["pixel_shift_by_row"][3] = 8.9e76;
  const auto m = parse_metadata(j.dump(), "mutated.json");
  ASSERT_FALSE(m.has_value());
  EXPECT_NE(m.error().find("pixel_shift_by_row"), std::string::npos) << m.error();
  EXPECT_NE(m.error().find("mutated.json"), std::string::npos) << m.error();
}

TEST(OusterMetadata, NestedFieldsOfFw3) {
  if (!have_data()) GTEST_SKIP() << "no " << kMetaDir;
  const auto m = load_metadata(kMetaDir + "3_0_1_os-122246000293-128.json");
  ASSERT_TRUE(m.has_value()) << m.error();
  // Values read off the JSON file.
  EXPECT_EQ(m->prod_line, "OS-1-128");
  EXPECT_EQ(m->serial, 122246000293ULL);
  EXPECT_EQ(m->init_id, 1629346U);
  EXPECT_EQ(m->udp_profile_lidar, "RNG19_RFL8_SIG16_NIR16_DUAL");
  EXPECT_EQ(m->udp_profile_imu, "LEGACY");
  EXPECT_EQ(m->lidar_mode, "1024x10");
  EXPECT_DOUBLE_EQ(m->fps, 10.0);
  EXPECT_EQ(m->udp_port_lidar, 7502);
  EXPECT_DOUBLE_EQ(m->beam_to_lidar_transform(0, 3), 16.721);
  EXPECT_DOUBLE_EQ(m->lidar_to_sensor_transform(0, 0), -1.0);
  EXPECT_DOUBLE_EQ(m->lidar_to_sensor_transform(2, 3), 38.195);
  EXPECT_EQ(m->column_window[0], 0);
  EXPECT_EQ(m->column_window[1], 1023);
}

TEST(OusterMetadata, ImuFormatAndWindowFromPcapMetadata) {
  if (!have_data()) GTEST_SKIP() << "no " << kMetaDir;
  const auto imu = load_metadata(kPcapDir + "imu_zm_no_lidar_0.json");
  ASSERT_TRUE(imu.has_value()) << imu.error();
  EXPECT_EQ(imu->udp_profile_imu, "ACCEL32_GYRO32_NMEA");
  EXPECT_EQ(imu->imu_measurements_per_packet, 8);
  EXPECT_EQ(imu->header_type, "STANDARD");
  const auto win = load_metadata(kPcapDir + "windowed_frame2_0.json");
  ASSERT_TRUE(win.has_value()) << win.error();
  EXPECT_EQ(win->column_window[0], 370);
  EXPECT_EQ(win->column_window[1], 85);
  const auto fusa = load_metadata(kPcapDir + "OS-1-128_767798045_1024x10_20230712_120049.json");
  ASSERT_TRUE(fusa.has_value()) << fusa.error();
  EXPECT_EQ(fusa->header_type, "FUSA");
}

TEST(OusterMetadata, GarbageTextNeverCrashes) {
  EXPECT_FALSE(parse_metadata("", "empty.json").has_value());
  EXPECT_FALSE(parse_metadata("[1,2,3]", "array.json").has_value());
  EXPECT_FALSE(parse_metadata("{\"lidar_mode\": 5}", "x.json").has_value());
  const auto e = parse_metadata("{\"lidar_mode\": \"1024x10\", \"beam_altitude_angles\": \"no\"}",
                                "typed.json");
  ASSERT_FALSE(e.has_value());
  EXPECT_NE(e.error().find("typed.json"), std::string::npos);
  EXPECT_NE(e.error().find("beam_altitude_angles"), std::string::npos);
}

TEST(OusterMetadata, RandomTruncationsAndByteFlipsNeverCrash) {
  if (!have_data()) GTEST_SKIP() << "no " << kMetaDir;
  std::ifstream in(kMetaDir + "2_5_0_os-992146000760-128.json");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  ASSERT_FALSE(text.empty());
  std::mt19937 rng(1234);
  int failures = 0;
  constexpr int kTrials = 200;
  for (int i = 0; i < kTrials; ++i) {
    std::string t =
        text.substr(0, std::uniform_int_distribution<std::size_t>(0, text.size() - 2)(rng));
    if (!parse_metadata(t, "cut.json").has_value()) ++failures;
    std::string f = text;
    f[std::uniform_int_distribution<std::size_t>(0, f.size() - 1)(rng)] =
        static_cast<char>(std::uniform_int_distribution<int>(0, 255)(rng));
    (void)parse_metadata(f, "flip.json");
  }
  EXPECT_EQ(failures, kTrials);  // a strict prefix of an object is never valid JSON
}

}  // namespace
