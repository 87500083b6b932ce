#include "liod/dataset/trajectory_io.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <optional>
#include <string>
#include <system_error>
#include <utility>

#include "liod/math/so3.hpp"

namespace liod::dataset {
namespace {

/// Number of fields of a TUM line, of a KITTI line and the minimum of an EuRoC line.
constexpr std::size_t kTumFields = 8;
constexpr std::size_t kKittiFields = 12;
constexpr std::size_t kEurocMinFields = 8;
/// Exponents beyond this make any non-zero time overflow int64 ns (or vanish below 1 ns).
constexpr int kMaxDecimalExponent = 40;
/// Quaternions shorter than this cannot be normalised.
constexpr double kMinQuaternionNorm = 1e-9;
/// Largest |R^T R - I| entry accepted for a KITTI rotation block before projection onto SO(3).
constexpr double kMaxKittiOrthogonalityError = 1e-3;
/// Decimal digits of the ns part of a time in seconds.
constexpr int kNsDecimals = 9;

std::string where(const std::filesystem::path& path, std::size_t line) {
  return path.string() + ":" + std::to_string(line) + ": ";
}

bool is_blank_or_comment(std::string_view line) {
  const auto first = line.find_first_not_of(" \t");
  return first == std::string_view::npos || line[first] == '#';
}

std::vector<std::string_view> split_whitespace(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

std::string_view trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t");
  return s.substr(first, last - first + 1);
}

std::vector<std::string_view> split_commas(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const auto comma = line.find(',', start);
    out.push_back(
        trim(line.substr(start, comma == std::string_view::npos ? comma : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

std::optional<double> parse_double(std::string_view text) {
  double value = 0.0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (ec != std::errc{} || ptr != end || !std::isfinite(value)) return std::nullopt;
  return value;
}

/// Reads a whole file as lines (a trailing '\r' removed); nullopt when it cannot be opened.
std::optional<std::vector<std::string>> read_lines(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return std::nullopt;
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(std::move(line));
  }
  if (in.bad()) return std::nullopt;
  return lines;
}

std::string cannot_open(const std::filesystem::path& path) {
  return path.string() + ": cannot open file for reading";
}

/// Appends a pose after checking its stamp against the previous one; an error message otherwise.
std::optional<std::string> append_pose(Trajectory& out, const StampedPose& pose,
                                       DuplicateStamps duplicates,
                                       const std::filesystem::path& path, std::size_t line) {
  if (!out.empty()) {
    const StampNs previous = out.back().stamp_ns;
    if (pose.stamp_ns < previous) {
      return where(path, line) + "time " + format_ns_as_seconds(pose.stamp_ns) +
             " s goes backwards (previous pose at " + format_ns_as_seconds(previous) + " s)";
    }
    if (pose.stamp_ns == previous) {
      if (duplicates == DuplicateStamps::kReject) {
        return where(path, line) + "time " + format_ns_as_seconds(pose.stamp_ns) +
               " s repeats the previous pose's time";
      }
      return std::nullopt;
    }
  }
  out.push_back(pose);
  return std::nullopt;
}

/// Unit quaternion from (w, x, y, z) read from a file; error text when it cannot be normalised.
std::expected<Eigen::Quaterniond, std::string> make_unit_quaternion(double w, double x, double y,
                                                                    double z) {
  Eigen::Quaterniond q(w, x, y, z);
  const double norm = q.norm();
  if (!(norm > kMinQuaternionNorm)) return std::unexpected(std::string("zero-length quaternion"));
  q.coeffs() /= norm;
  return q;
}

/// Parses `count` numeric fields starting at `first`; the error names the field number (1-based).
std::expected<std::vector<double>, std::string> parse_fields(
    const std::vector<std::string_view>& fields, std::size_t first, std::size_t count) {
  std::vector<double> values(count);
  for (std::size_t i = 0; i < count; ++i) {
    const auto v = parse_double(fields[first + i]);
    if (!v) {
      return std::unexpected("field " + std::to_string(first + i + 1) + " '" +
                             std::string(fields[first + i]) + "' is not a finite number");
    }
    values[i] = *v;
  }
  return values;
}

}  // namespace

std::expected<StampNs, std::string> parse_seconds_to_ns(std::string_view text) {
  const auto fail = [&](const char* why) {
    return std::unexpected("invalid time '" + std::string(text) + "': " + why);
  };
  std::size_t i = 0;
  bool negative = false;
  if (i < text.size() && (text[i] == '+' || text[i] == '-')) {
    negative = text[i] == '-';
    ++i;
  }
  std::string mantissa;  // every digit of the mantissa, the decimal point removed
  int point = 0;         // digits of the mantissa before the decimal point
  bool seen_point = false;
  for (; i < text.size(); ++i) {
    const char c = text[i];
    if (c >= '0' && c <= '9') {
      mantissa.push_back(c);
      if (!seen_point) ++point;
    } else if (c == '.' && !seen_point) {
      seen_point = true;
    } else {
      break;
    }
  }
  if (mantissa.empty()) return fail("no digits");
  if (i < text.size() && (text[i] == 'e' || text[i] == 'E')) {
    ++i;
    bool exp_negative = false;
    if (i < text.size() && (text[i] == '+' || text[i] == '-')) {
      exp_negative = text[i] == '-';
      ++i;
    }
    int exponent = 0;
    const std::size_t exp_start = i;
    for (; i < text.size() && text[i] >= '0' && text[i] <= '9'; ++i) {
      exponent = exponent * 10 + (text[i] - '0');
      if (exponent > kMaxDecimalExponent) return fail("exponent out of range");
    }
    if (i == exp_start) return fail("exponent without digits");
    point += exp_negative ? -exponent : exponent;
  }
  if (i != text.size()) return fail("unexpected character");

  // The value in ns is the mantissa's digit string with the decimal point after digit point + 9.
  const int integer_digits = point + kNsDecimals;
  const int num_digits = static_cast<int>(mantissa.size());
  std::int64_t ns = 0;
  for (int d = 0; d < std::max(integer_digits, 0); ++d) {
    const int digit = d < num_digits ? mantissa[static_cast<std::size_t>(d)] - '0' : 0;
    if (__builtin_mul_overflow(ns, std::int64_t{10}, &ns) ||
        __builtin_add_overflow(ns, std::int64_t{digit}, &ns)) {
      return fail("out of the int64 nanosecond range");
    }
  }
  if (integer_digits >= 0 && integer_digits < num_digits &&
      mantissa[static_cast<std::size_t>(integer_digits)] >= '5') {
    if (__builtin_add_overflow(ns, std::int64_t{1}, &ns)) {
      return fail("out of the int64 nanosecond range");
    }
  }
  return negative ? -ns : ns;
}

std::string format_ns_as_seconds(StampNs stamp_ns) {
  const bool negative = stamp_ns < 0;
  const auto magnitude = negative ? 0ULL - static_cast<unsigned long long>(stamp_ns)
                                  : static_cast<unsigned long long>(stamp_ns);
  const auto ns_per_s = static_cast<unsigned long long>(kNsPerSecond);
  std::array<char, 32> buffer{};
  std::snprintf(buffer.data(), buffer.size(), "%s%llu.%09llu", negative ? "-" : "",
                magnitude / ns_per_s, magnitude % ns_per_s);
  return std::string(buffer.data());
}

TrajectoryResult read_tum(const std::filesystem::path& path, const TrajectoryReadOptions& options) {
  const auto lines = read_lines(path);
  if (!lines) return std::unexpected(cannot_open(path));
  Trajectory out;
  out.reserve(lines->size());
  for (std::size_t n = 0; n < lines->size(); ++n) {
    const std::size_t line_no = n + 1;
    const std::string_view line = (*lines)[n];
    if (is_blank_or_comment(line)) continue;
    const auto fields = split_whitespace(line);
    if (fields.size() != kTumFields) {
      return std::unexpected(where(path, line_no) +
                             "expected 8 fields 't tx ty tz qx qy qz qw', got " +
                             std::to_string(fields.size()));
    }
    const auto stamp = parse_seconds_to_ns(fields[0]);
    if (!stamp) return std::unexpected(where(path, line_no) + stamp.error());
    const auto v = parse_fields(fields, 1, kTumFields - 1);
    if (!v) return std::unexpected(where(path, line_no) + v.error());
    const auto& x = *v;
    const auto q = make_unit_quaternion(x[6], x[3], x[4], x[5]);
    if (!q) return std::unexpected(where(path, line_no) + q.error());
    const StampedPose pose{*stamp, *q, Eigen::Vector3d(x[0], x[1], x[2])};
    if (auto err = append_pose(out, pose, options.duplicate_stamps, path, line_no)) {
      return std::unexpected(*err);
    }
  }
  return out;
}

std::expected<void, std::string> write_tum(const std::filesystem::path& path,
                                           std::span<const StampedPose> poses) {
  auto writer = TumWriter::open(path);
  if (!writer) return std::unexpected(writer.error());
  for (const StampedPose& pose : poses) writer->write(pose);
  return writer->close();
}

std::expected<TumWriter, std::string> TumWriter::open(const std::filesystem::path& path) {
  std::FILE* file = std::fopen(path.c_str(), "w");
  if (file == nullptr) return std::unexpected(path.string() + ": cannot open file for writing");
  TumWriter w(file, path);
  w.ok_ = std::fputs("# timestamp[s] tx ty tz qx qy qz qw\n", file) >= 0;
  return w;
}

TumWriter::TumWriter(std::FILE* file, std::filesystem::path path)
    : file_(file), path_(std::move(path)) {}

TumWriter::TumWriter(TumWriter&& other) noexcept
    : file_(std::exchange(other.file_, nullptr)),
      path_(std::move(other.path_)),
      count_(other.count_),
      ok_(other.ok_) {}

TumWriter& TumWriter::operator=(TumWriter&& other) noexcept {
  if (this != &other) {
    if (file_ != nullptr) std::fclose(file_);
    file_ = std::exchange(other.file_, nullptr);
    path_ = std::move(other.path_);
    count_ = other.count_;
    ok_ = other.ok_;
  }
  return *this;
}

TumWriter::~TumWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

void TumWriter::write(const StampedPose& pose) {
  if (file_ == nullptr || !ok_) return;
  const Eigen::Quaterniond q = pose.q.normalized();
  ok_ = std::fprintf(file_, "%s %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n",
                     format_ns_as_seconds(pose.stamp_ns).c_str(), pose.p.x(), pose.p.y(),
                     pose.p.z(), q.x(), q.y(), q.z(), q.w()) > 0;
  if (ok_) ++count_;
}

std::expected<void, std::string> TumWriter::close() {
  if (file_ == nullptr) return std::unexpected(path_.string() + ": already closed");
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (!(ok_ && closed)) return std::unexpected(path_.string() + ": write failed");
  return {};
}

Eigen::Matrix3d kitti_R_cam_body() {
  Eigen::Matrix3d R_cam_body;
  // Columns: the body axes x (forward), y (left), z (up) expressed in the camera frame.
  R_cam_body.col(0) = Eigen::Vector3d(0.0, 0.0, 1.0);
  R_cam_body.col(1) = Eigen::Vector3d(-1.0, 0.0, 0.0);
  R_cam_body.col(2) = Eigen::Vector3d(0.0, -1.0, 0.0);
  return R_cam_body;
}

StampedPose kitti_camera_to_body(const StampedPose& T_cam0_cam) {
  const Eigen::Quaterniond q_cam_body(kitti_R_cam_body());
  StampedPose T_world_body;
  T_world_body.stamp_ns = T_cam0_cam.stamp_ns;
  T_world_body.q = (q_cam_body.conjugate() * T_cam0_cam.q * q_cam_body).normalized();
  T_world_body.p = q_cam_body.conjugate() * T_cam0_cam.p;
  return T_world_body;
}

TrajectoryResult read_kitti(const std::filesystem::path& poses_path,
                            const std::filesystem::path& times_path, KittiFrame frame,
                            DuplicateStamps duplicate_stamps) {
  const auto lines = read_lines(poses_path);
  if (!lines) return std::unexpected(cannot_open(poses_path));

  // Stamps: one per data line of the times file, or 10 Hz.
  std::vector<StampNs> stamps;
  std::vector<std::size_t> stamp_lines;
  if (!times_path.empty()) {
    const auto time_lines = read_lines(times_path);
    if (!time_lines) return std::unexpected(cannot_open(times_path));
    for (std::size_t n = 0; n < time_lines->size(); ++n) {
      const std::string_view line = (*time_lines)[n];
      if (is_blank_or_comment(line)) continue;
      const auto fields = split_whitespace(line);
      if (fields.size() != 1) {
        return std::unexpected(where(times_path, n + 1) + "expected 1 time in seconds, got " +
                               std::to_string(fields.size()) + " fields");
      }
      const auto stamp = parse_seconds_to_ns(fields[0]);
      if (!stamp) return std::unexpected(where(times_path, n + 1) + stamp.error());
      stamps.push_back(*stamp);
      stamp_lines.push_back(n + 1);
    }
  }

  Trajectory out;
  out.reserve(lines->size());
  std::size_t pose_index = 0;
  for (std::size_t n = 0; n < lines->size(); ++n) {
    const std::size_t line_no = n + 1;
    const std::string_view line = (*lines)[n];
    if (is_blank_or_comment(line)) continue;
    const auto fields = split_whitespace(line);
    if (fields.size() != kKittiFields) {
      return std::unexpected(where(poses_path, line_no) +
                             "expected 12 fields (3x4 pose matrix, row-major), got " +
                             std::to_string(fields.size()));
    }
    const auto v = parse_fields(fields, 0, kKittiFields);
    if (!v) return std::unexpected(where(poses_path, line_no) + v.error());
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) R(r, c) = (*v)[static_cast<std::size_t>(4 * r + c)];
      t(r) = (*v)[static_cast<std::size_t>(4 * r + 3)];
    }
    const double orthogonality_error =
        (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (!(orthogonality_error < kMaxKittiOrthogonalityError) || R.determinant() < 0.0) {
      return std::unexpected(where(poses_path, line_no) +
                             "the 3x3 block is not a rotation matrix (|R^T R - I| = " +
                             std::to_string(orthogonality_error) + ")");
    }
    StampedPose pose;
    if (times_path.empty()) {
      pose.stamp_ns = static_cast<StampNs>(pose_index) * kKittiDefaultPeriodNs;
    } else if (pose_index < stamps.size()) {
      pose.stamp_ns = stamps[pose_index];
    } else {
      return std::unexpected(where(poses_path, line_no) + "pose " + std::to_string(pose_index + 1) +
                             " has no time: " + times_path.string() + " holds only " +
                             std::to_string(stamps.size()) + " times");
    }
    pose.q = Eigen::Quaterniond(math::orthonormalize(R)).normalized();
    pose.p = t;
    if (frame == KittiFrame::kBodyZUp) pose = kitti_camera_to_body(pose);
    const std::optional<std::string> err =
        times_path.empty()
            ? append_pose(out, pose, duplicate_stamps, poses_path, line_no)
            : append_pose(out, pose, duplicate_stamps, times_path, stamp_lines[pose_index]);
    if (err) return std::unexpected(*err);
    ++pose_index;
  }
  if (!times_path.empty() && pose_index != stamps.size()) {
    return std::unexpected(times_path.string() + ": holds " + std::to_string(stamps.size()) +
                           " times but " + poses_path.string() + " holds " +
                           std::to_string(pose_index) + " poses");
  }
  return out;
}

TrajectoryResult read_euroc_csv(const std::filesystem::path& path,
                                DuplicateStamps duplicate_stamps) {
  const auto lines = read_lines(path);
  if (!lines) return std::unexpected(cannot_open(path));
  Trajectory out;
  out.reserve(lines->size());
  for (std::size_t n = 0; n < lines->size(); ++n) {
    const std::size_t line_no = n + 1;
    const std::string_view line = (*lines)[n];
    if (is_blank_or_comment(line)) continue;
    const auto fields = split_commas(line);
    if (fields.size() < kEurocMinFields) {
      return std::unexpected(where(path, line_no) +
                             "expected at least 8 comma-separated fields "
                             "'timestamp_ns,p_x,p_y,p_z,q_w,q_x,q_y,q_z', got " +
                             std::to_string(fields.size()));
    }
    StampNs stamp = 0;
    const char* end = fields[0].data() + fields[0].size();
    const auto [ptr, ec] = std::from_chars(fields[0].data(), end, stamp);
    if (ec != std::errc{} || ptr != end) {
      return std::unexpected(where(path, line_no) + "field 1 '" + std::string(fields[0]) +
                             "' is not an integer timestamp in ns");
    }
    const auto v = parse_fields(fields, 1, kEurocMinFields - 1);
    if (!v) return std::unexpected(where(path, line_no) + v.error());
    const auto& x = *v;
    const auto q = make_unit_quaternion(x[3], x[4], x[5], x[6]);
    if (!q) return std::unexpected(where(path, line_no) + q.error());
    const StampedPose pose{stamp, *q, Eigen::Vector3d(x[0], x[1], x[2])};
    if (auto err = append_pose(out, pose, duplicate_stamps, path, line_no)) {
      return std::unexpected(*err);
    }
  }
  return out;
}

std::expected<TrajectoryFormat, std::string> parse_trajectory_format(std::string_view name) {
  if (name == "tum") return TrajectoryFormat::kTum;
  if (name == "kitti") return TrajectoryFormat::kKitti;
  if (name == "euroc") return TrajectoryFormat::kEuroc;
  return std::unexpected("unknown trajectory format '" + std::string(name) +
                         "' (expected tum, kitti, euroc or auto)");
}

std::expected<TrajectoryFormat, std::string> detect_trajectory_format(
    const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return std::unexpected(cannot_open(path));
  if (path.extension() == ".csv") return TrajectoryFormat::kEuroc;
  std::string line;
  std::size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (is_blank_or_comment(line)) continue;
    if (line.find(',') != std::string::npos) return TrajectoryFormat::kEuroc;
    const std::size_t fields = split_whitespace(line).size();
    if (fields == kKittiFields) return TrajectoryFormat::kKitti;
    if (fields == kTumFields) return TrajectoryFormat::kTum;
    return std::unexpected(where(path, line_no) +
                           "cannot detect the trajectory format: " + std::to_string(fields) +
                           " fields (TUM has 8, KITTI 12, EuRoC is comma-separated)");
  }
  return std::unexpected(path.string() + ": no data lines, cannot detect the trajectory format");
}

TrajectoryResult read_trajectory(const std::filesystem::path& path, std::string_view format,
                                 const TrajectoryReadOptions& options) {
  std::expected<TrajectoryFormat, std::string> kind =
      format == "auto" ? detect_trajectory_format(path) : parse_trajectory_format(format);
  if (!kind) return std::unexpected(kind.error());
  switch (*kind) {
    case TrajectoryFormat::kTum:
      return read_tum(path, options);
    case TrajectoryFormat::kEuroc:
      return read_euroc_csv(path, options.duplicate_stamps);
    case TrajectoryFormat::kKitti: {
      std::filesystem::path times = options.kitti_times_path;
      if (times.empty()) {
        std::filesystem::path sibling = path;
        sibling.replace_filename(path.stem().string() + "_times.txt");
        std::error_code ec;
        if (std::filesystem::is_regular_file(sibling, ec)) times = sibling;
      }
      return read_kitti(path, times, options.kitti_frame, options.duplicate_stamps);
    }
  }
  return std::unexpected(path.string() + ": unhandled trajectory format");
}

}  // namespace liod::dataset
