#pragma once
/// @file trajectory_io.hpp
/// Trajectory files: TUM (`t tx ty tz qx qy qz qw`), KITTI odometry poses (3x4 row-major, one pose
/// per line, optional times file) and EuRoC ground-truth CSV (`#timestamp [ns],p_x,p_y,p_z,q_w,q_x,
/// q_y,q_z,...`). Every pose is T_world_frame: `q` is R_world_frame, `p` the frame origin in the
/// world [m]; stamps are int64 ns.
///
/// Readers return the poses sorted by stamp or an error message of the form `path:line: what`. They
/// never throw on malformed input. All functions are reentrant (no shared state).

#include <Eigen/Geometry>
#include <cstddef>
#include <cstdio>
#include <expected>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "liod/types/pose.hpp"
#include "liod/types/stamp.hpp"

namespace liod::dataset {

using Trajectory = std::vector<StampedPose>;
using TrajectoryResult = std::expected<Trajectory, std::string>;

/// What a reader does with a pose whose stamp equals the previous one. Decreasing stamps are always
/// an error. (The real TUM RGB-D file fr2_desk_groundtruth.txt repeats one stamp, at line 10863.)
enum class DuplicateStamps {
  kReject,     ///< error naming the line
  kKeepFirst,  ///< the repeated pose is dropped
};

/// Frame in which KITTI poses are returned.
enum class KittiFrame {
  kCamera,   ///< as in the file: T_cam0_cam of the left camera (x right, y down, z forward)
  kBodyZUp,  ///< converted with kitti_camera_to_body(): x forward, y left, z up
};

/// File formats understood by read_trajectory().
enum class TrajectoryFormat { kTum, kKitti, kEuroc };

struct TrajectoryReadOptions {
  DuplicateStamps duplicate_stamps = DuplicateStamps::kKeepFirst;
  KittiFrame kitti_frame = KittiFrame::kCamera;
  /// KITTI times file (one time in seconds per line). Empty: read_trajectory() uses
  /// `<stem>_times.txt` beside the poses file when it exists, otherwise 10 Hz from t = 0.
  std::filesystem::path kitti_times_path;
};

/// Nominal KITTI odometry frame period when no times file is given (10 Hz) [ns].
inline constexpr StampNs kKittiDefaultPeriodNs = kNsPerSecond / 10;

/// Parses a decimal time in seconds ("1403715273.26214", "-0.5", "1.037359e-01") exactly to ns,
/// without going through a double; digits below 1 ns are rounded half away from zero. Errors name
/// the text.
std::expected<StampNs, std::string> parse_seconds_to_ns(std::string_view text);

/// Formats ns as seconds with exactly 9 decimals ("1403715273.262140000"), exact for every int64.
std::string format_ns_as_seconds(StampNs stamp_ns);

/// Reads a TUM trajectory: one pose per line, `t tx ty tz qx qy qz qw` separated by whitespace
/// (t in seconds, parsed exactly), `#` comment lines and blank lines skipped. Quaternions are
/// normalised (a zero quaternion is an error); stamps must increase (see DuplicateStamps).
TrajectoryResult read_tum(const std::filesystem::path& path,
                          const TrajectoryReadOptions& options = {});

/// Writes a TUM trajectory with a one-line `#` header: time with 9 decimals (exact), position and
/// quaternion with %.9f. read_tum(write_tum(x)) reproduces stamps exactly and p, q to 1e-9.
std::expected<void, std::string> write_tum(const std::filesystem::path& path,
                                           std::span<const StampedPose> poses);

/// write_tum() one pose at a time, for a producer that should not keep its whole trajectory in
/// memory (liod-replay over a long recording). Same format; the file is complete after close().
/// Not thread-safe.
class TumWriter {
 public:
  /// Creates (truncates) the file and writes the header; the error names the path.
  static std::expected<TumWriter, std::string> open(const std::filesystem::path& path);

  TumWriter(TumWriter&& other) noexcept;
  TumWriter& operator=(TumWriter&& other) noexcept;
  TumWriter(const TumWriter&) = delete;
  TumWriter& operator=(const TumWriter&) = delete;
  /// Closes the file if close() was not called (errors then go unreported).
  ~TumWriter();

  /// Appends one pose (buffered). A write error is remembered and reported by close().
  void write(const StampedPose& pose);
  /// Poses written so far.
  [[nodiscard]] std::size_t count() const { return count_; }
  /// Flushes and closes; the error names the path. Further writes are ignored.
  std::expected<void, std::string> close();

 private:
  TumWriter(std::FILE* file, std::filesystem::path path);
  std::FILE* file_ = nullptr;
  std::filesystem::path path_;
  std::size_t count_ = 0;
  bool ok_ = true;
};

/// Reads KITTI odometry poses: 12 numbers per line, the 3x4 matrix [R | t] row-major, T_cam0_cam of
/// the left camera (x right, y down, z forward). Stamps come from `times_path` (one time in seconds
/// per line, same line count as the poses) or, when it is empty, from a 10 Hz clock starting at 0.
/// The rotation block is projected onto SO(3) (the file has 7 significant digits).
TrajectoryResult read_kitti(const std::filesystem::path& poses_path,
                            const std::filesystem::path& times_path = {},
                            KittiFrame frame = KittiFrame::kCamera,
                            DuplicateStamps duplicate_stamps = DuplicateStamps::kKeepFirst);

/// Fixed rotation R_cam_body between a z-up body frame (x forward, y left, z up) and the KITTI
/// camera frame (x right, y down, z forward): body x = cam z, body y = -cam x, body z = -cam y.
/// The body origin is the camera origin (no lever arm).
Eigen::Matrix3d kitti_R_cam_body();

/// Converts a KITTI camera pose to the z-up body convention for use as robot motion:
/// T_world_body = C^-1 * T_cam0_cam * C with C = [R_cam_body | 0] (body -> camera), where the world
/// frame is the body frame at the first camera pose cam0. (Written with C' = C^-1 = R_body_cam
/// this is the same as C' * T_cam0_cam * C'^-1.) The first pose stays the identity.
StampedPose kitti_camera_to_body(const StampedPose& T_cam0_cam);

/// Reads EuRoC ground truth CSV: `timestamp_ns,p_x,p_y,p_z,q_w,q_x,q_y,q_z[,...]` (extra columns,
/// e.g. velocity and biases, ignored), `#` header/comment lines skipped, fields may be padded
/// with spaces. Quaternions are normalised.
TrajectoryResult read_euroc_csv(const std::filesystem::path& path,
                                DuplicateStamps duplicate_stamps = DuplicateStamps::kKeepFirst);

/// "tum" | "kitti" | "euroc" -> format; error naming the text otherwise ("auto" is not a format,
/// see detect_trajectory_format()).
std::expected<TrajectoryFormat, std::string> parse_trajectory_format(std::string_view name);

/// Guesses the format of a file: `.csv` extension or a comma in the first data line -> EuRoC;
/// 12 whitespace-separated fields -> KITTI; 8 -> TUM. Error when the file is unreadable or the
/// first data line fits none.
std::expected<TrajectoryFormat, std::string> detect_trajectory_format(
    const std::filesystem::path& path);

/// Reads a trajectory in `format`: "tum", "kitti", "euroc" or "auto" (detect_trajectory_format()).
TrajectoryResult read_trajectory(const std::filesystem::path& path, std::string_view format,
                                 const TrajectoryReadOptions& options = {});

}  // namespace liod::dataset
