/// @file test_config.cpp
/// liod_config: the shipped config/liod.yaml, print/load round trips, validation errors and
/// --set overrides, all checked key by key through the registry.

#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <set>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include "liod/config/config.hpp"
#include "liod/config/registry.hpp"

namespace liod::config {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::IsEmpty;
using ::testing::Not;

const std::filesystem::path kShippedConfig =
    std::filesystem::path{LIOD_SOURCE_DIR} / "config" / "liod.yaml";

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

/// The single error message of a failed parse (fails the test if there is not exactly one).
std::string single_error(const std::expected<LiodConfig, ConfigError>& result) {
  EXPECT_FALSE(result.has_value());
  if (result.has_value()) return {};
  EXPECT_EQ(result.error().messages.size(), 1U) << result.error().to_string();
  return result.error().to_string();
}

std::string parse_error(const std::string& yaml, const std::vector<std::string>& sets = {}) {
  return single_error(parse_config(yaml, "liod.yaml", sets));
}

/// Keys whose values differ between two configurations.
std::vector<std::string> differing_keys(const LiodConfig& a, const LiodConfig& b) {
  std::vector<std::string> keys;
  for (const auto& spec : default_registry().keys()) {
    if (!(spec.get(a) == spec.get(b))) keys.push_back(spec.path);
  }
  return keys;
}

/// A valid value different from the key's default, close to it (so cross-key constraints of
/// the defaults keep holding), with a long decimal expansion to exercise round-trip precision.
ConfigValue nudged_value(const KeySpec& spec) {
  const ConfigValue value = spec.get(LiodConfig{});
  auto nudge = [&spec](double v, double fraction) {
    const double hi = spec.upper ? spec.upper->value : v + 1.0;
    const double lo = spec.lower ? spec.lower->value : v - 1.0;
    return hi > v ? v + fraction * (hi - v) : v - fraction * (v - lo);
  };
  switch (spec.type) {
    case ValueType::kBool:
      return ConfigValue{!std::get<bool>(value)};
    case ValueType::kInt: {
      // v + 1 or v - 1, else the first value the key's own check accepts (e.g. a baud rate).
      const auto v = std::get<std::int64_t>(value);
      for (const std::int64_t candidate : {v + 1, v - 1, std::int64_t{115200}, std::int64_t{0}}) {
        ConfigValue c{candidate};
        if (candidate != v && !validate_value(spec, c)) return c;
      }
      return ConfigValue{v + 1};
    }
    case ValueType::kDouble:
      return ConfigValue{nudge(std::get<double>(value), 0.0123456789)};
    case ValueType::kVector3: {
      Eigen::Vector3d v = std::get<Eigen::Vector3d>(value);
      for (Eigen::Index i = 0; i < 3; ++i)
        v[i] = nudge(v[i], 0.0123456789 * static_cast<double>(i + 1));
      return ConfigValue{v};
    }
    case ValueType::kMatrix3: {
      const Eigen::Matrix3d r =
          Eigen::AngleAxisd(0.3, Eigen::Vector3d(1.0, -2.0, 3.0).normalized()).toRotationMatrix();
      return ConfigValue{Eigen::Matrix3d{r * std::get<Eigen::Matrix3d>(value)}};
    }
    case ValueType::kString:
      // The first variant the key's own check accepts (addresses and topic names have rules).
      for (const std::string& candidate :
           {std::get<std::string>(value) + "_x", std::string{"10.1.2.3"},
            std::get<std::string>(value) + "/x"}) {
        ConfigValue v{candidate};
        if (!validate_value(spec, v)) return v;
      }
      return ConfigValue{std::get<std::string>(value) + "_x"};
    case ValueType::kEnum:
      for (const auto& allowed : spec.allowed) {
        if (allowed != std::get<std::string>(value)) return ConfigValue{allowed};
      }
      return value;
  }
  return value;
}

/// `path=value` for --set, the value printed as YAML.
std::string set_item(const KeySpec& spec, const ConfigValue& value) {
  return spec.path + "=" + format_value(value);
}

// ---------------------------------------------------------------- registry and shipped file

TEST(ConfigRegistry, DefaultRegistryIsSound) {
  const auto& registry = default_registry();
  EXPECT_THAT(registry.problems(), IsEmpty());
  // No key count here: config/liod.yaml is the list of keys, checked against the registry both
  // ways (ConfigShippedFile), so a new key touches its field, its registration and its entry in
  // the shipped file only (registry.hpp).
  EXPECT_FALSE(registry.keys().empty());
  std::set<std::string> paths;
  for (const auto& spec : registry.keys()) {
    EXPECT_TRUE(paths.insert(spec.path).second) << spec.path;
    EXPECT_FALSE(spec.description.empty()) << spec.path;
    EXPECT_NE(spec.path.find('.'), std::string::npos) << spec.path << " is not in a section";
  }
  for (const char* section :
       {"preprocess", "mapping", "update", "init", "lidar", "imu", "publish", "runtime"}) {
    EXPECT_TRUE(registry.is_section(section)) << section;
    EXPECT_FALSE(registry.section_description(section).empty()) << section;
  }
}

TEST(ConfigRegistry, EveryKeyIsBoundToItsOwnField) {
  // Setting one key through --set changes exactly that key, and nothing else.
  for (const auto& spec : default_registry().keys()) {
    LiodConfig config;
    const ConfigValue value = nudged_value(spec);
    const auto applied = apply_overrides(config, std::vector{set_item(spec, value)});
    ASSERT_TRUE(applied.has_value()) << applied.error().to_string();
    EXPECT_EQ(differing_keys(config, LiodConfig{}), std::vector<std::string>{spec.path});
    EXPECT_TRUE(spec.get(config) == value) << spec.path;
  }
}

TEST(ConfigRegistry, BindingsReachTheOdometryConfigFields) {
  LiodConfig config;
  const std::vector<std::string> sets = {"preprocess.blind=1.5",
                                         "preprocess.point_filter_num=3",
                                         "mapping.acc_cov=0.25",
                                         "mapping.b_gyr_cov=2e-5",
                                         "mapping.time_offset=-0.01",
                                         "mapping.alpha_del=0.3",
                                         "mapping.extrinsic_est_en=true",
                                         "update.knn=7",
                                         "init.window=2.5"};
  ASSERT_TRUE(apply_overrides(config, sets).has_value());
  const OdometryConfig& o = config.odometry;
  EXPECT_EQ(o.preprocess.blind, 1.5);
  EXPECT_EQ(o.preprocess.point_filter_num, 3);
  EXPECT_EQ(o.imu.acc_cov, 0.25);
  EXPECT_EQ(o.imu.b_gyr_cov, 2e-5);
  EXPECT_EQ(o.extrinsic.time_offset, -0.01);
  EXPECT_EQ(o.map.alpha_del, 0.3);
  EXPECT_TRUE(o.extrinsic.extrinsic_est_en);
  EXPECT_EQ(o.update.knn, 7);
  EXPECT_EQ(o.init.window, 2.5);
}

/// Every value of a named enum round-trips through its text, and the texts are distinct.
template <NamedEnum Enum>
void expect_names_round_trip() {
  std::set<std::string_view> texts;
  for (const EnumName<Enum>& entry : enum_names(Enum{})) {
    EXPECT_TRUE(texts.insert(entry.text).second) << entry.text;
    EXPECT_EQ(to_string(entry.value), entry.text);
    EXPECT_EQ(from_string<Enum>(entry.text), entry.value) << entry.text;
  }
  EXPECT_EQ(from_string<Enum>("no_such_value"), std::nullopt);
  EXPECT_EQ(from_string<Enum>(""), std::nullopt);
}

TEST(ConfigEnums, NamesRoundTrip) {
  expect_names_round_trip<ImuSource>();
  expect_names_round_trip<CanProtocol>();
  expect_names_round_trip<StampSource>();
  EXPECT_EQ(from_string<ImuSource>("CAN"), std::nullopt);  // case-sensitive, as validation
  EXPECT_EQ(to_string(static_cast<ImuSource>(200)), "");
}

/// The enum keys, each with its enum's field.
struct EnumKeyCase {
  std::string path;
  std::vector<std::string> allowed;  ///< as printed, in order
};

const std::vector<EnumKeyCase>& enum_key_cases() {
  static const std::vector<EnumKeyCase> cases{
      {"imu.source", {"lidar", "xsens_usb", "xsens_serial", "can"}},
      {"imu.can_protocol", {"j1939", "xsens"}},
      {"publish.stamp_source", {"host", "sensor"}},
  };
  return cases;
}

TEST(ConfigEnums, EveryAllowedValueLoadsIntoTheEnum) {
  for (const auto& c : enum_key_cases()) {
    const KeySpec* spec = default_registry().find(c.path);
    ASSERT_NE(spec, nullptr) << c.path;
    EXPECT_EQ(spec->type, ValueType::kEnum) << c.path;
    EXPECT_EQ(spec->allowed, c.allowed) << c.path;
    const std::string section = c.path.substr(0, c.path.find('.'));
    const std::string leaf = c.path.substr(c.path.find('.') + 1);
    for (const std::string& value : c.allowed) {
      // From a file, and from --set; printed back as the same text.
      const auto from_file = parse_config(section + ":\n  " + leaf + ": " + value + "\n", "e.yaml");
      ASSERT_TRUE(from_file.has_value()) << from_file.error().to_string();
      EXPECT_TRUE(spec->get(*from_file) == ConfigValue{value}) << c.path << " " << value;
      const auto from_set = parse_config("", "e.yaml", std::vector{c.path + "=" + value});
      ASSERT_TRUE(from_set.has_value()) << from_set.error().to_string();
      EXPECT_TRUE(spec->get(*from_set) == ConfigValue{value}) << c.path << " " << value;
      EXPECT_THAT(print_config(*from_file), HasSubstr("\n  " + leaf + ": " + value + "\n"));
    }
  }
  // The fields are the enums.
  const auto loaded = parse_config(
      "imu:\n  source: xsens_serial\n  can_protocol: xsens\npublish:\n  stamp_source: sensor\n",
      "e.yaml");
  ASSERT_TRUE(loaded.has_value()) << loaded.error().to_string();
  EXPECT_EQ(loaded->imu.source, ImuSource::kXsensSerial);
  EXPECT_EQ(loaded->imu.can_protocol, CanProtocol::kXsens);
  EXPECT_EQ(loaded->publish.stamp_source, StampSource::kSensor);
  const LiodConfig defaults;
  EXPECT_EQ(defaults.imu.source, ImuSource::kLidar);
  EXPECT_EQ(defaults.imu.can_protocol, CanProtocol::kJ1939);
  EXPECT_EQ(defaults.publish.stamp_source, StampSource::kHost);
}

TEST(ConfigEnums, WrongValueNamesTheKeyAndTheAllowedValues) {
  for (const auto& c : enum_key_cases()) {
    std::string allowed = "allowed one of: ";
    for (std::size_t i = 0; i < c.allowed.size(); ++i) {
      allowed += (i > 0 ? ", " : "") + c.allowed[i];
    }
    const std::string section = c.path.substr(0, c.path.find('.'));
    const std::string leaf = c.path.substr(c.path.find('.') + 1);
    EXPECT_THAT(parse_error(section + ":\n  " + leaf + ": gps\n"),
                AllOf(HasSubstr("liod.yaml:2: " + c.path + " = gps: not an allowed value"),
                      HasSubstr(allowed)));
    // Case matters; a quoted or a sequence value is no better.
    std::string upper = c.allowed.front();
    std::transform(upper.begin(), upper.end(), upper.begin(),
                   [](unsigned char ch) { return static_cast<char>(std::toupper(ch)); });
    EXPECT_THAT(parse_error("", {c.path + "=" + upper}),
                AllOf(HasSubstr("--set: " + c.path + " = " + upper), HasSubstr(allowed)));
    EXPECT_THAT(parse_error("", {c.path + "=[" + c.allowed.front() + "]"}),
                AllOf(HasSubstr("--set: " + c.path), HasSubstr("wrong type"), HasSubstr(allowed)));
  }
}

TEST(ConfigShippedFile, LoadsAndEqualsTheStructDefaults) {
  const auto loaded = load_config_file(kShippedConfig);
  ASSERT_TRUE(loaded.has_value()) << loaded.error().to_string();
  const LiodConfig defaults;
  for (const auto& spec : default_registry().keys()) {
    EXPECT_TRUE(spec.get(*loaded) == spec.get(defaults))
        << spec.path << ": file " << format_value(spec.get(*loaded)) << ", struct "
        << format_value(spec.get(defaults));
  }
}

TEST(ConfigShippedFile, DocumentsEveryKeyWithUnitAndDefault) {
  const std::string text = read_text(kShippedConfig);
  ASSERT_FALSE(text.empty());
  EXPECT_THAT(check_documentation(text, kShippedConfig.string()), IsEmpty());
  // Every key also appears literally as `name:` in the file.
  for (const auto& spec : default_registry().keys()) {
    const std::string leaf = spec.path.substr(spec.path.rfind('.') + 1);
    EXPECT_THAT(text, HasSubstr(leaf + ":")) << spec.path;
  }
  // ... and the file documents nothing else: one `# unit: ... | default: ...` line per registered
  // key (a key dropped from the registry leaves no stale entry; an unregistered key fails to load,
  // LoadsAndEqualsTheStructDefaults).
  std::size_t unit_lines = 0;
  std::istringstream lines{text};
  for (std::string line; std::getline(lines, line);) {
    const auto first = line.find_first_not_of(' ');
    if (first != std::string::npos && line.compare(first, 8, "# unit: ") == 0) ++unit_lines;
  }
  EXPECT_EQ(unit_lines, default_registry().keys().size());
}

TEST(ConfigDocumentation, ReportsMissingKeysAndComments) {
  std::string text = read_text(kShippedConfig);
  // Remove the line `  knn: 5` and the unit/default line above `gravity:`.
  const auto knn = text.find("  knn: ");
  ASSERT_NE(knn, std::string::npos);
  text.erase(knn, text.find('\n', knn) - knn + 1);
  const auto gravity_unit = text.find("# unit: m/s^2 | default: 9.80665");
  ASSERT_NE(gravity_unit, std::string::npos);
  text.erase(gravity_unit, text.find('\n', gravity_unit) - gravity_unit + 1);
  const auto problems = check_documentation(text, "doc.yaml");
  ASSERT_EQ(problems.size(), 2U) << ::testing::PrintToString(problems);
  EXPECT_THAT(problems, ::testing::Contains(AllOf(HasSubstr("update.knn"), HasSubstr("missing"))));
  EXPECT_THAT(problems, ::testing::Contains(AllOf(HasSubstr("mapping.gravity"),
                                                  HasSubstr("unit: m/s^2 | default: 9.80665"))));
}

// ---------------------------------------------------------------- printing

TEST(ConfigPrint, DefaultsPrintDocumentedAndLoadBack) {
  const std::string printed = print_config(LiodConfig{});
  EXPECT_THAT(check_documentation(printed, "printed"), IsEmpty());
  const auto loaded = parse_config(printed, "printed");
  ASSERT_TRUE(loaded.has_value()) << loaded.error().to_string();
  EXPECT_THAT(differing_keys(*loaded, LiodConfig{}), IsEmpty());
}

TEST(ConfigPrint, NonDefaultValuesRoundTripExactly) {
  LiodConfig config;
  std::vector<std::string> sets;
  for (const auto& spec : default_registry().keys())
    sets.push_back(set_item(spec, nudged_value(spec)));
  const auto applied = apply_overrides(config, sets);
  ASSERT_TRUE(applied.has_value()) << applied.error().to_string();
  ASSERT_EQ(differing_keys(config, LiodConfig{}).size(), default_registry().keys().size());

  const std::string printed = print_config(config);
  const auto loaded = parse_config(printed, "printed");
  ASSERT_TRUE(loaded.has_value()) << loaded.error().to_string() << "\n" << printed;
  EXPECT_THAT(differing_keys(*loaded, config), IsEmpty()) << printed;
  // The printed text shows units and descriptions as comments.
  EXPECT_THAT(printed, HasSubstr("# unit: (m/s^2)^2 | default: 0.1"));
  EXPECT_THAT(printed, HasSubstr("# Accelerometer noise variance"));
}

// ---------------------------------------------------------------- loading

TEST(ConfigLoad, MissingKeysTakeDefaults) {
  const auto partial = parse_config("mapping:\n  acc_cov: 0.2\ninit:\n", "partial.yaml");
  ASSERT_TRUE(partial.has_value()) << partial.error().to_string();
  EXPECT_EQ(partial->odometry.imu.acc_cov, 0.2);
  EXPECT_EQ(differing_keys(*partial, LiodConfig{}), std::vector<std::string>{"mapping.acc_cov"});

  for (const char* empty : {"", "# only a comment\n", "~\n"}) {
    const auto loaded = parse_config(empty, "empty.yaml");
    ASSERT_TRUE(loaded.has_value()) << loaded.error().to_string();
    EXPECT_THAT(differing_keys(*loaded, LiodConfig{}), IsEmpty());
  }
}

TEST(ConfigLoad, FastLio2StyleValuesAreAccepted) {
  const auto loaded = parse_config(
      "preprocess:\n  blind: 4\n  point_filter_num: 4\n"
      // FAST-LIO2's velodyne.yaml det_range; its avia.yaml's 450 with cube_side_length 1000
      // makes FAST-LIO2's local map move on every scan, which liod rejects with a message.
      "mapping:\n  acc_cov: 0.1\n  b_acc_cov: 0.0001\n  det_range: 100.0\n"
      "  extrinsic_est_en:  false\n  extrinsic_T: [ 0.04165, 0.02326, -0.0284 ]\n"
      "  extrinsic_R: [ 1, 0, 0,\n                 0, 1, 0,\n                 0, 0, 1]\n",
      "avia.yaml");
  ASSERT_TRUE(loaded.has_value()) << loaded.error().to_string();
  EXPECT_EQ(loaded->odometry.preprocess.blind, 4.0);
  EXPECT_EQ(loaded->odometry.map.det_range, 100.0);
  EXPECT_EQ(loaded->odometry.extrinsic.extrinsic_T, Eigen::Vector3d(0.04165, 0.02326, -0.0284));
  EXPECT_EQ(loaded->odometry.extrinsic.extrinsic_R, Eigen::Matrix3d::Identity());
}

TEST(ConfigLoad, UnknownKeySuggestsTheClosestKey) {
  const std::string typo = parse_error("mapping:\n  acc_covv: 0.1\n");
  EXPECT_THAT(typo, AllOf(HasSubstr("liod.yaml:2:"), HasSubstr("mapping.acc_covv = 0.1"),
                          HasSubstr("unknown key"), HasSubstr("did you mean mapping.acc_cov?")));
  // FAST-LIO2's filter_size_surf written under mapping: the right name in another section.
  EXPECT_THAT(parse_error("mapping:\n  filter_size_surf: 0.3\n"),
              AllOf(HasSubstr("mapping.filter_size_surf = 0.3"),
                    HasSubstr("did you mean preprocess.filter_size_surf?")));
  EXPECT_THAT(parse_error("mappin:\n  acc_cov: 0.1\n"),
              AllOf(HasSubstr("liod.yaml:1: mappin"), HasSubstr("did you mean mapping?")));
  EXPECT_THAT(parse_error("update:\n  max_iterations: 3\n"),
              HasSubstr("did you mean update.max_iteration?"));
  // Nothing close: no suggestion. (FAST-LIO2's common: section makes a FAST-LIO2 file,
  // test_fastlio.)
  const std::string far = parse_error("telemetry:\n  broker: localhost\n");
  EXPECT_THAT(far, AllOf(HasSubstr("telemetry = {...}"), HasSubstr("unknown key"),
                         Not(HasSubstr("did you mean"))));
}

TEST(ConfigLoad, WrongTypesAreErrors) {
  EXPECT_THAT(parse_error("mapping:\n  acc_cov: abc\n"),
              AllOf(HasSubstr("liod.yaml:2: mapping.acc_cov = abc: wrong type"),
                    HasSubstr("a number"), HasSubstr("0 < value <= 100")));
  EXPECT_THAT(parse_error("mapping:\n  acc_cov: \"0.1\"\n"),
              AllOf(HasSubstr("mapping.acc_cov = \"0.1\""), HasSubstr("quoted string")));
  EXPECT_THAT(parse_error("mapping:\n  acc_cov:\n"),
              AllOf(HasSubstr("mapping.acc_cov = null"), HasSubstr("wrong type")));
  EXPECT_THAT(parse_error("mapping:\n  extrinsic_est_en: 1\n"),
              AllOf(HasSubstr("mapping.extrinsic_est_en = 1"), HasSubstr("true or false")));
  EXPECT_THAT(parse_error("update:\n  max_iteration: 4.5\n"),
              AllOf(HasSubstr("update.max_iteration = 4.5"), HasSubstr("an integer")));
  EXPECT_THAT(
      parse_error("mapping:\n  extrinsic_T: [0.1, 0.2]\n"),
      AllOf(HasSubstr("mapping.extrinsic_T = [0.1, 0.2]"), HasSubstr("a sequence of 3 numbers")));
  EXPECT_THAT(parse_error("mapping:\n  extrinsic_T: [0.1, x, 0.2]\n"),
              AllOf(HasSubstr("mapping.extrinsic_T = [0.1, x, 0.2]"), HasSubstr("element 1")));
  EXPECT_THAT(parse_error("mapping:\n  extrinsic_R: [1, 0, 0, 0, 1, 0]\n"),
              AllOf(HasSubstr("mapping.extrinsic_R"), HasSubstr("a sequence of 9 numbers")));
  EXPECT_THAT(parse_error("mapping: 3\n"),
              AllOf(HasSubstr("mapping = 3"), HasSubstr("expected a section")));
  EXPECT_THAT(parse_error("mapping:\n  acc_cov: {a: 1}\n"),
              AllOf(HasSubstr("mapping.acc_cov"), HasSubstr("got a mapping")));
}

TEST(ConfigLoad, OutOfRangeValuesAreErrors) {
  // The message format of the brief, with the line number added.
  EXPECT_EQ(parse_error("mapping:\n  acc_cov: -1\n"),
            "liod.yaml:2: mapping.acc_cov = -1: out of range, allowed 0 < value <= 100 "
            "[(m/s^2)^2]");
  // Exclusive and inclusive bounds.
  EXPECT_THAT(parse_error("mapping:\n  acc_cov: 0\n"),
              HasSubstr("mapping.acc_cov = 0: out of range"));
  EXPECT_TRUE(parse_config("mapping:\n  acc_cov: 100\n", "x").has_value());
  EXPECT_THAT(parse_error("mapping:\n  alpha_bal: 1\n"),
              AllOf(HasSubstr("mapping.alpha_bal = 1: out of range"), HasSubstr("value < 1")));
  EXPECT_TRUE(parse_config("mapping:\n  alpha_bal: 0.5\n", "x").has_value());
  EXPECT_THAT(parse_error("update:\n  knn: 2\n"),
              AllOf(HasSubstr("update.knn = 2: out of range"), HasSubstr("3 <= value <= 50")));
  EXPECT_THAT(
      parse_error("update:\n  num_threads: 99999999999999999999\n"),
      AllOf(HasSubstr("update.num_threads = 99999999999999999999"), HasSubstr("out of range")));
  EXPECT_THAT(parse_error("mapping:\n  extrinsic_T: [0, 0, 11]\n"),
              AllOf(HasSubstr("mapping.extrinsic_T = [0, 0, 11]"), HasSubstr("element 2"),
                    HasSubstr("-10 <= value <= 10 [m]")));
  EXPECT_THAT(parse_error("mapping:\n  gyr_cov: nan\n"),
              AllOf(HasSubstr("mapping.gyr_cov = nan"), HasSubstr("not a finite number")));
}

TEST(ConfigLoad, ExtrinsicRotationIsChecked) {
  EXPECT_THAT(parse_error("mapping:\n  extrinsic_R: [1.1, 0, 0, 0, 1, 0, 0, 0, 1]\n"),
              AllOf(HasSubstr("liod.yaml:2: mapping.extrinsic_R = [1.1, 0, 0, 0, 1, 0, 0, 0, 1]"),
                    HasSubstr("not a rotation"), HasSubstr("orthonormal")));
  // A reflection is orthonormal but has det -1.
  EXPECT_THAT(parse_error("mapping:\n  extrinsic_R: [1, 0, 0, 0, 1, 0, 0, 0, -1]\n"),
              AllOf(HasSubstr("mapping.extrinsic_R = [1, 0, 0, 0, 1, 0, 0, 0, -1]"),
                    HasSubstr("det = -1")));
  // An error of 1e-4 (a rotation written with 4 decimals) is beyond the tolerance.
  EXPECT_THAT(parse_error("mapping:\n  extrinsic_R: [0.7071, -0.7071, 0, 0.7071, 0.7071, 0, 0, 0, "
                          "1]\n"),
              HasSubstr("not a rotation"));

  // A rotation perturbed by 1e-8 is accepted and re-orthonormalised.
  const Eigen::Matrix3d r =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -0.4, 0.5).normalized()).toRotationMatrix();
  const Eigen::Matrix3d perturbed = r + 1e-8 * Eigen::Matrix3d::Ones();
  LiodConfig config;
  const auto applied = apply_overrides(config, std::vector{std::string{"mapping.extrinsic_R="} +
                                                           format_value(ConfigValue{perturbed})});
  ASSERT_TRUE(applied.has_value()) << applied.error().to_string();
  const Eigen::Matrix3d& result = config.odometry.extrinsic.extrinsic_R;
  EXPECT_LT((result.transpose() * result - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(),
            1e-14);
  EXPECT_NEAR(result.determinant(), 1.0, 1e-14);
  EXPECT_LT((result - r).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_GT((result - perturbed).cwiseAbs().maxCoeff(), 1e-9);  // it did change
}

TEST(ConfigLoad, YamlSyntaxErrorNamesTheLine) {
  // Line 3 is indented deeper than its sibling on line 2: an illegal mapping value.
  const std::string error = parse_error("mapping:\n  acc_cov: 0.1\n    gyr_cov: 0.1\n");
  EXPECT_THAT(error, AllOf(HasSubstr("liod.yaml:3:"), HasSubstr("YAML syntax error")));
  // An unclosed flow sequence.
  EXPECT_THAT(parse_error("mapping:\n  extrinsic_T: [0, 0, 0\n"),
              AllOf(HasSubstr("liod.yaml:"), HasSubstr("YAML syntax error")));
}

TEST(ConfigLoad, ReportsAllErrorsNotJustTheFirst) {
  const auto result = parse_config(
      "preprocess:\n  blind: -1\nmapping:\n  acc_covv: 0.1\n  gyr_cov: x\nupdate:\n  knn: 1\n",
      "many.yaml");
  ASSERT_FALSE(result.has_value());
  const auto& messages = result.error().messages;
  ASSERT_EQ(messages.size(), 4U) << result.error().to_string();
  EXPECT_THAT(messages[0], HasSubstr("many.yaml:2: preprocess.blind = -1"));
  EXPECT_THAT(messages[1], HasSubstr("many.yaml:4: mapping.acc_covv = 0.1"));
  EXPECT_THAT(messages[2], HasSubstr("many.yaml:5: mapping.gyr_cov = x"));
  EXPECT_THAT(messages[3], HasSubstr("many.yaml:7: update.knn = 1"));
}

TEST(ConfigLoad, DuplicateKeysAreErrors) {
  EXPECT_THAT(parse_error("mapping:\n  acc_cov: 0.1\n  acc_cov: 0.2\n"),
              AllOf(HasSubstr("liod.yaml:3: mapping.acc_cov = 0.2"), HasSubstr("duplicate"),
                    HasSubstr("line 2")));
}

TEST(ConfigLoad, CrossKeyConstraintsAreChecked) {
  EXPECT_THAT(parse_error("preprocess:\n  blind: 90\n  max_range: 80\n"),
              AllOf(HasSubstr("liod.yaml: preprocess.blind = 90, preprocess.max_range = 80"),
                    HasSubstr("preprocess.blind < preprocess.max_range")));
  EXPECT_THAT(parse_error("", {"mapping.det_range=600"}),
              AllOf(HasSubstr("mapping.det_range = 600, mapping.cube_side_length = 1000"),
                    HasSubstr("--set")));
}

TEST(ConfigLoad, MalformedDocumentsNeverThrow) {
  for (const char* text :
       {"[1, 2, 3]\n", "just a scalar\n", "? [a, b]\n: 1\n", "mapping: !!binary aGVsbG8=\n",
        "\t\x01\xff: \x02\n", "mapping: &a\n  acc_cov: *a\n", "mapping:\n  - acc_cov: 1\n"}) {
    std::expected<LiodConfig, ConfigError> result;
    EXPECT_NO_THROW(result = parse_config(text, "bad.yaml")) << text;
    EXPECT_FALSE(result.has_value()) << text;
    if (!result.has_value()) {
      EXPECT_THAT(result.error().to_string(), HasSubstr("bad.yaml")) << text;
    }
  }
}

TEST(ConfigLoad, MissingFileNamesThePath) {
  const auto result = load_config_file("/nonexistent/dir/liod.yaml");
  ASSERT_FALSE(result.has_value());
  EXPECT_THAT(result.error().to_string(),
              AllOf(HasSubstr("/nonexistent/dir/liod.yaml"), HasSubstr("cannot open")));
}

/// A fresh directory for files a test writes, removed at the end of the test.
class TempDir {
 public:
  TempDir()
      : path_(std::filesystem::temp_directory_path() /
              ("liod_test_config_" + std::to_string(::getpid()) + "_" +
               ::testing::UnitTest::GetInstance()->current_test_info()->name())) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  ~TempDir() { std::filesystem::remove_all(path_); }
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

std::string load_error(const std::filesystem::path& path) {
  return single_error(load_config_file(path));
}

TEST(ConfigLoad, NonRegularFilesAreRefusedNamingWhatTheyAre) {
  const TempDir dir;
  EXPECT_THAT(load_error(dir.path()), AllOf(HasSubstr(dir.path().string() + ": is a directory"),
                                            HasSubstr("not a configuration file")));
  EXPECT_THAT(load_error("/dev/zero"), HasSubstr("/dev/zero: is a character device"));
  EXPECT_THAT(load_error("/dev/null"), HasSubstr("/dev/null: is a character device"));

  // A FIFO without a writer: refused at once, not waited on. Should the load block, a writer
  // opened and closed here ends its wait (EOF), so the test fails instead of hanging.
  const std::filesystem::path fifo = dir.path() / "liod.yaml";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0) << std::strerror(errno);
  auto pending = std::async(std::launch::async, [&] { return load_config_file(fifo); });
  if (pending.wait_for(std::chrono::seconds(10)) != std::future_status::ready) {
    const int writer = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK);
    if (writer >= 0) ::close(writer);
    ADD_FAILURE() << "loading a FIFO waited for a writer";
  }
  const auto result = pending.get();
  ASSERT_FALSE(result.has_value());
  EXPECT_THAT(result.error().to_string(), HasSubstr(fifo.string() + ": is a FIFO (named pipe)"));
}

TEST(ConfigLoad, FilesLargerThanTheLimitAreRefusedUnread) {
  const TempDir dir;
  const std::filesystem::path at_limit = dir.path() / "at_limit.yaml";
  {
    std::ofstream out(at_limit, std::ios::binary);
    const std::string line(99, '#');
    for (std::size_t n = 0; n < kMaxConfigFileBytes; n += line.size() + 1) {
      out << line.substr(0, std::min(line.size(), kMaxConfigFileBytes - n - 1)) << '\n';
    }
  }
  ASSERT_EQ(std::filesystem::file_size(at_limit), kMaxConfigFileBytes);
  EXPECT_TRUE(load_config_file(at_limit).has_value()) << "a comment-only file at the limit loads";
  std::filesystem::resize_file(at_limit, kMaxConfigFileBytes + 1);
  EXPECT_THAT(load_error(at_limit), AllOf(HasSubstr(at_limit.string() + ": 1048577 bytes"),
                                          HasSubstr("larger than the 1048576 bytes (1 MiB)")));

  // 10 MB of unknown keys (once 40 s, 743 MB and 450k printed lines): one message.
  const std::filesystem::path huge = dir.path() / "huge.yaml";
  {
    std::ofstream out(huge, std::ios::binary);
    for (int i = 0; out.tellp() < 10'000'000; ++i) out << "unknown_key_" << i << ": 1\n";
  }
  EXPECT_THAT(load_error(huge), HasSubstr("larger than the 1048576 bytes (1 MiB)"));
}

TEST(ConfigLoad, PrintsTheFirstErrorsAndCountsTheRest) {
  std::string yaml = "lidar:\n";
  for (int i = 0; i < 30; ++i) yaml += "  port" + std::to_string(i) + ": 1\n";
  const auto result = parse_config(yaml, "many.yaml");
  ASSERT_FALSE(result.has_value());
  const auto& messages = result.error().messages;
  ASSERT_EQ(messages.size(), 30U) << "every problem is kept";
  const std::string text = result.error().to_string();
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 20) << text;
  EXPECT_THAT(text, HasSubstr("lidar.port19 = 1"));
  EXPECT_THAT(text, Not(HasSubstr("lidar.port20 = ")));
  EXPECT_THAT(text, testing::EndsWith("\n... and 10 more"));
  // Typo suggestions (an edit distance per known key) only for the printed ones: thousands of
  // unknown keys are refused fast.
  EXPECT_THAT(messages[19], HasSubstr("did you mean lidar.port?"));
  EXPECT_THAT(messages[20],
              AllOf(HasSubstr("lidar.port20 = 1: unknown key"), Not(HasSubstr("did you mean"))));
  // At the bound nothing is left out.
  yaml = "lidar:\n";
  for (int i = 0; i < 20; ++i) yaml += "  port" + std::to_string(i) + ": 1\n";
  EXPECT_THAT(parse_config(yaml, "some.yaml").error().to_string(), Not(HasSubstr("... and")));
}

// ---------------------------------------------------------------- --set overrides

TEST(ConfigOverrides, ApplyAfterTheFile) {
  const auto loaded = parse_config(
      "mapping:\n  acc_cov: 0.2\n  gyr_cov: 0.3\n", "liod.yaml",
      std::vector<std::string>{"mapping.acc_cov=0.4", "mapping.extrinsic_T=[0.1,0,0.2]",
                               "update.max_iteration = 3", "mapping.time_offset_est_en=true",
                               "init={window: 2, static_acc_std: 0.05}"});
  ASSERT_TRUE(loaded.has_value()) << loaded.error().to_string();
  const OdometryConfig& o = loaded->odometry;
  EXPECT_EQ(o.imu.acc_cov, 0.4);
  EXPECT_EQ(o.imu.gyr_cov, 0.3);
  EXPECT_EQ(o.extrinsic.extrinsic_T, Eigen::Vector3d(0.1, 0.0, 0.2));
  EXPECT_EQ(o.update.max_iteration, 3);
  EXPECT_TRUE(o.extrinsic.time_offset_est_en);
  EXPECT_EQ(o.init.window, 2.0);
  EXPECT_EQ(o.init.static_acc_std, 0.05);
  EXPECT_EQ(differing_keys(*loaded, LiodConfig{}).size(), 7U);

  // The shipped file with overrides.
  const auto shipped = load_config_file(kShippedConfig, std::vector<std::string>{"update.knn=8"});
  ASSERT_TRUE(shipped.has_value()) << shipped.error().to_string();
  EXPECT_EQ(shipped->odometry.update.knn, 8);
}

TEST(ConfigOverrides, BadOverridesNameSet) {
  EXPECT_EQ(parse_error("", {"mapping.acc_cov=-1"}),
            "--set: mapping.acc_cov = -1: out of range, allowed 0 < value <= 100 [(m/s^2)^2]");
  EXPECT_THAT(parse_error("", {"mapping.acc_covv=0.1"}),
              AllOf(HasSubstr("--set: mapping.acc_covv = 0.1: unknown key"),
                    HasSubstr("did you mean mapping.acc_cov?")));
  EXPECT_THAT(parse_error("", {"mapping.acc_cov"}),
              AllOf(HasSubstr("--set"), HasSubstr("mapping.acc_cov"), HasSubstr("key.path=value")));
  EXPECT_THAT(parse_error("", {"mapping.extrinsic_T=[0.1,0"}),
              AllOf(HasSubstr("--set: mapping.extrinsic_T = [0.1,0"), HasSubstr("YAML syntax")));
  EXPECT_THAT(parse_error("", {"mapping.extrinsic_T=[0.1,0]"}),
              AllOf(HasSubstr("--set: mapping.extrinsic_T = [0.1,0]"), HasSubstr("3 numbers")));
  EXPECT_THAT(parse_error("", {"update.knn="}),
              AllOf(HasSubstr("--set: update.knn"), HasSubstr("wrong type")));
  EXPECT_THAT(parse_error("", {"mapping.extrinsic_R=[0,1,0,1,0,0,0,0,1]"}),
              AllOf(HasSubstr("--set: mapping.extrinsic_R = [0,1,0,1,0,0,0,0,1]"),
                    HasSubstr("not a rotation")));
}

TEST(ConfigOverrides, AllOrNothing) {
  LiodConfig config;
  const auto result = apply_overrides(
      config, std::vector<std::string>{"mapping.acc_cov=0.3", "update.knn=1", "init.window=x"});
  ASSERT_FALSE(result.has_value());
  EXPECT_EQ(result.error().messages.size(), 2U) << result.error().to_string();
  EXPECT_THAT(differing_keys(config, LiodConfig{}), IsEmpty());
}

// ---------------------------------------------------------------- extension

/// An enum of the test's own, named as enum_names.hpp describes.
enum class OutputClock : std::uint8_t { kSensor, kHost };
constexpr std::array<EnumName<OutputClock>, 2> kOutputClockNames{
    {{"sensor", OutputClock::kSensor}, {"host", OutputClock::kHost}}};
constexpr std::span<const EnumName<OutputClock>> enum_names(OutputClock) {
  return kOutputClockNames;
}

TEST(ConfigExtension, CustomRegistryWithEnumsAndNestedSections) {
  // A stand-in for a new module's section: an enum bound through make_key and a three-level
  // path, both stored in existing fields so the test needs no new LiodConfig member.
  OutputClock stamp_storage = OutputClock::kSensor;
  ConfigRegistry registry;
  register_odometry_keys(registry);
  registry.add_section("runtime", "Process settings.");
  registry.add(
      make_key({.path = "publish.stamp_source", .description = "Which clock stamps outputs."},
               [&stamp_storage](auto&) -> OutputClock& { return stamp_storage; }));
  registry.add(make_key(
      {.path = "runtime.threads.count",
       .description = "Worker threads.",
       .lower = ge(1),
       .upper = le(8)},
      [](auto& c) -> auto& { return c.odometry.update.num_threads; }));
  registry.add(make_key(
      {.path = "runtime.threads.batch",
       .description = "Points per batch, even.",
       .lower = ge(2),
       .upper = le(64),
       .check = [](const ConfigValue& v) -> std::optional<std::string> {
         if (std::get<std::int64_t>(v) % 2 == 0) return std::nullopt;
         return "odd, allowed an even number";
       }},
      [](auto& c) -> auto& { return c.odometry.update.max_iteration; }));
  ASSERT_THAT(registry.problems(), IsEmpty());
  EXPECT_TRUE(registry.is_section("runtime.threads"));
  EXPECT_THAT(single_error(parse_config(
                  "", "x", std::vector<std::string>{"runtime.threads.batch=5"}, registry)),
              HasSubstr("--set: runtime.threads.batch = 5: odd, allowed an even number"));

  const auto loaded =
      parse_config("publish:\n  stamp_source: host\nruntime:\n  threads:\n    count: 4\n",
                   "ext.yaml", {}, registry);
  ASSERT_TRUE(loaded.has_value()) << loaded.error().to_string();
  EXPECT_EQ(stamp_storage, OutputClock::kHost);
  EXPECT_EQ(loaded->odometry.update.num_threads, 4);

  const std::string printed = print_config(*loaded, registry);
  EXPECT_THAT(printed,
              AllOf(HasSubstr("runtime:\n"), HasSubstr("  threads:\n"), HasSubstr("    count: 4\n"),
                    HasSubstr("allowed: one of: sensor, host")));
  EXPECT_THAT(check_documentation(printed, "printed", registry), IsEmpty());
  const auto reloaded = parse_config(printed, "printed", {}, registry);
  ASSERT_TRUE(reloaded.has_value()) << reloaded.error().to_string();
  EXPECT_EQ(reloaded->odometry.update.num_threads, 4);

  const std::string bad_enum =
      single_error(parse_config("publish:\n  stamp_source: gps\n", "ext.yaml", {}, registry));
  EXPECT_THAT(bad_enum, AllOf(HasSubstr("ext.yaml:2: publish.stamp_source = gps"),
                              HasSubstr("one of: sensor, host")));
  EXPECT_THAT(
      single_error(parse_config("runtime:\n  threads:\n    cont: 2\n", "ext.yaml", {}, registry)),
      HasSubstr("did you mean runtime.threads.count?"));
}

TEST(ConfigExtension, RegistrationMistakesAreRecorded) {
  ConfigRegistry registry;
  auto acc = [](auto& c) -> auto& {
    return c.odometry.imu.acc_cov;
  };
  registry.add(make_key({.path = "a.x", .description = "x"}, acc));
  registry.add(make_key({.path = "a.x", .description = "twice"}, acc));
  registry.add(make_key({.path = "a.x.y", .description = "under a key"}, acc));
  registry.add(make_key({.path = "a", .description = "a section"}, acc));
  registry.add(make_key({.path = "a.bad default", .description = "space"}, acc));
  registry.add(
      make_key({.path = "a.z", .description = "default 0.1 out of range", .lower = gt(1.0)}, acc));
  registry.add(KeySpec{.path = "a.unbound", .description = "no binding"});
  // Allowed values belong to enums (a string key with a list is a string compare downstream).
  registry.add(make_key(
      {.path = "a.text", .description = "a string", .allowed = {"p", "q"}},
      [](auto& c) -> auto& { return c.lidar.model; }));
  // An enum whose default has no name.
  OutputClock unnamed_storage = static_cast<OutputClock>(7);
  registry.add(make_key({.path = "a.clock", .description = "default without a name"},
                        [&unnamed_storage](auto&) -> OutputClock& { return unnamed_storage; }));
  EXPECT_EQ(registry.problems().size(), 8U) << ::testing::PrintToString(registry.problems());
  EXPECT_THAT(registry.problems(),
              ::testing::Contains(AllOf(HasSubstr("a.text"), HasSubstr("not an enum"))));
  EXPECT_THAT(registry.problems(),
              ::testing::Contains(AllOf(HasSubstr("a.clock"), HasSubstr("one of: sensor, host"))));
  // a.x, a.z and a.clock (recorded, default reported)
  EXPECT_EQ(registry.keys().size(), 3U);
  // A broken registry makes every load fail loudly instead of silently ignoring keys.
  EXPECT_FALSE(parse_config("", "x", {}, registry).has_value());
}

}  // namespace
}  // namespace liod::config
