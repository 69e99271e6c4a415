// Profilometer lines as real drivers deliver them (issue 22, item 2), before the sweep assembly:
//  - decodeProfilePoints reads one line from a packed point buffer of any layout (a PointCloud2's bytes: field offsets,
//    point_step and padding, float32 or float64, either byte order, height 1 or N). Points with a non-finite
//    coordinate (NaN, +-Inf: REP-117's out-of-range) are invalid and not kept.
//  - retimeArrivalStamps re-estimates acquisition times for a driver that stamps a line when it arrives
//    (keyence_experimental stamps ros::Time::now() on receipt): its stamps carry the transport's jitter, which at a
//    0.1 m/s sweep places lines 0.1 mm off per ms. The sensor takes lines at a steady rate, so the arrival order and
//    the measured line period give each line's time; what stays is a constant latency, which the profilometer's
//    time-offset calibration measures through the same driver (time_offset_s, negative for late stamps).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/perception/sweep_assembler.h"

namespace leaf_probe {

/// A coordinate's storage (sensor_msgs/PointField datatypes FLOAT32 = 7 and FLOAT64 = 8).
enum class PointScalar { kFloat32, kFloat64 };

struct PointFieldLayout {
  size_t offset = 0;
  PointScalar type = PointScalar::kFloat32;
};

/// The layout of a packed point buffer (what a PointCloud2's header says about its data).
struct PointBufferLayout {
  PointFieldLayout x, y, z;
  size_t point_step = 0;
  size_t row_step = 0;
  size_t width = 0;
  size_t height = 0;
  bool big_endian = false;
};

struct DecodedProfile {
  std::vector<Eigen::Vector3f> points;  ///< valid points only, in buffer order
  size_t invalid_points = 0;            ///< points with a NaN or infinite coordinate
};

/// Reads the x, y, z of every point. Fails, naming what is wrong, on a layout the buffer cannot hold (a field past
/// point_step, a row past row_step, fewer bytes than height * row_step).
Result<DecodedProfile> decodeProfilePoints(const uint8_t* data, size_t size, const PointBufferLayout& layout);

/// What re-timing found in the arrival stamps.
struct LineRetiming {
  double period_s = 0.0;     ///< the measured line period (the driver's delivery rate)
  double jitter_s = 0.0;     ///< RMS of the arrival stamps about the re-estimated times
  size_t runs = 0;           ///< stretches without a delivery gap
  size_t missing_lines = 0;  ///< lines the delivery gaps between runs say never arrived
};

struct RetimingConfig {
  /// A delivery gap longer than this many measured periods plus 6 jitter RMS splits the lines into runs (a stalled
  /// driver); within a run, lines are taken one period apart.
  double gap_periods = 20.0;
  /// Fewer lines than this: too few to measure a period; the stamps are kept.
  size_t min_lines = 8;
};

/// Rewrites `profiles` (in arrival order, stamps non-decreasing) with times one measured period apart within each
/// run: a least-squares fit of the arrival stamps against the arrival index, with one period for the whole window and
/// one start per run, so the mean of the stamps is kept (the latency stays for the time offset to take). Line indices
/// count on across runs by the lines the gaps say were lost.
Result<LineRetiming> retimeArrivalStamps(std::vector<ScanProfile>& profiles, const RetimingConfig& config = {});

}  // namespace leaf_probe
