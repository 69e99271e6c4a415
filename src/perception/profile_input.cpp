#include "leaf_probe/perception/profile_input.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "leaf_probe/common/byte_order.h"

namespace leaf_probe {

namespace {

size_t scalarSize(PointScalar type) { return type == PointScalar::kFloat64 ? 8 : 4; }

double readScalar(const uint8_t* at, PointScalar type, bool swap) {
  uint8_t bytes[8];
  const size_t n = scalarSize(type);
  std::memcpy(bytes, at, n);
  if (swap) std::reverse(bytes, bytes + n);
  if (type == PointScalar::kFloat64) {
    double v = 0.0;
    std::memcpy(&v, bytes, 8);
    return v;
  }
  float v = 0.0f;
  std::memcpy(&v, bytes, 4);
  return v;
}

}  // namespace

Result<DecodedProfile> decodeProfilePoints(const uint8_t* data, size_t size, const PointBufferLayout& layout) {
  DecodedProfile out;
  const size_t count = layout.width * layout.height;
  if (count == 0) return out;
  const PointFieldLayout* fields[3] = {&layout.x, &layout.y, &layout.z};
  const char* names[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    if (fields[k]->offset + scalarSize(fields[k]->type) > layout.point_step) {
      return Error{std::string("field ") + names[k] + " at offset " + std::to_string(fields[k]->offset) +
                   " does not fit a point of " + std::to_string(layout.point_step) + " bytes"};
    }
  }
  if (layout.row_step < layout.width * layout.point_step) {
    return Error{"row_step " + std::to_string(layout.row_step) + " is shorter than width " +
                 std::to_string(layout.width) + " x point_step " + std::to_string(layout.point_step)};
  }
  if (data == nullptr || size < layout.height * layout.row_step) {
    return Error{"the data holds " + std::to_string(size) + " bytes, height x row_step needs " +
                 std::to_string(layout.height * layout.row_step)};
  }
  const bool swap = layout.big_endian != hostBigEndian();
  out.points.reserve(count);
  for (size_t row = 0; row < layout.height; ++row) {
    const uint8_t* row_data = data + row * layout.row_step;
    for (size_t col = 0; col < layout.width; ++col) {
      const uint8_t* point = row_data + col * layout.point_step;
      const double x = readScalar(point + layout.x.offset, layout.x.type, swap);
      const double y = readScalar(point + layout.y.offset, layout.y.type, swap);
      const double z = readScalar(point + layout.z.offset, layout.z.type, swap);
      const Eigen::Vector3f p(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
      if (p.allFinite()) {
        out.points.push_back(p);
      } else {
        ++out.invalid_points;
      }
    }
  }
  return out;
}

namespace {

/// The median over i of (a[i + k] - a[i]) / k: a period that a few delivery gaps do not move, with k lines averaging
/// the jitter out.
double robustPeriod(const std::vector<ScanProfile>& profiles) {
  const size_t n = profiles.size();
  const size_t k = std::max<size_t>(1, std::min<size_t>(32, n / 4));
  std::vector<double> slopes;
  slopes.reserve(n - k);
  for (size_t i = 0; i + k < n; ++i) slopes.push_back((profiles[i + k].stamp_s - profiles[i].stamp_s) / k);
  std::nth_element(slopes.begin(), slopes.begin() + slopes.size() / 2, slopes.end());
  return slopes[slopes.size() / 2];
}

}  // namespace

Result<LineRetiming> retimeArrivalStamps(std::vector<ScanProfile>& profiles, const RetimingConfig& config) {
  LineRetiming out;
  const size_t n = profiles.size();
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(profiles[i].stamp_s)) return Error{"line " + std::to_string(i) + " has no finite stamp"};
    if (i > 0 && profiles[i].stamp_s < profiles[i - 1].stamp_s) {
      return Error{"arrival stamps go backwards at line " + std::to_string(i)};
    }
  }
  out.runs = n > 0 ? 1 : 0;
  if (n < std::max<size_t>(config.min_lines, 2)) return out;
  const double rough = robustPeriod(profiles);
  if (!(rough > 0.0)) return Error{"the lines' arrival stamps do not advance (no line period to measure)"};

  // Runs: split where delivery stalled, beyond what the jitter explains. The jitter from the spread of successive
  // differences (MAD / sqrt 2): a stall is one large difference, which moves neither.
  std::vector<double> deviations(n - 1);
  for (size_t i = 1; i < n; ++i) deviations[i - 1] = profiles[i].stamp_s - profiles[i - 1].stamp_s;
  std::nth_element(deviations.begin(), deviations.begin() + deviations.size() / 2, deviations.end());
  const double median_difference = deviations[deviations.size() / 2];
  for (size_t i = 1; i < n; ++i) {
    deviations[i - 1] = std::abs(profiles[i].stamp_s - profiles[i - 1].stamp_s - median_difference);
  }
  std::nth_element(deviations.begin(), deviations.begin() + deviations.size() / 2, deviations.end());
  const double rough_jitter = 1.4826 * deviations[deviations.size() / 2] / std::sqrt(2.0);
  const double gap_s = config.gap_periods * rough + 6.0 * rough_jitter;
  std::vector<size_t> run_start{0};
  for (size_t i = 1; i < n; ++i) {
    if (profiles[i].stamp_s - profiles[i - 1].stamp_s > gap_s) run_start.push_back(i);
  }
  run_start.push_back(n);
  out.runs = run_start.size() - 1;

  // One period for all runs, one start per run (least squares of the stamps against the index within the run).
  double sxy = 0.0, sxx = 0.0;
  std::vector<double> mean_a(out.runs), mean_j(out.runs);
  for (size_t r = 0; r < out.runs; ++r) {
    const size_t b = run_start[r], e = run_start[r + 1];
    double sa = 0.0;
    for (size_t i = b; i < e; ++i) sa += profiles[i].stamp_s;
    mean_a[r] = sa / (e - b);
    mean_j[r] = 0.5 * static_cast<double>(e - b - 1);  // the mean of 0 .. n - 1
    for (size_t i = b; i < e; ++i) {
      const double dj = static_cast<double>(i - b) - mean_j[r];
      sxy += dj * (profiles[i].stamp_s - mean_a[r]);
      sxx += dj * dj;
    }
  }
  const double period = sxx > 0.0 ? sxy / sxx : rough;
  if (!(period > 0.0)) return Error{"the lines' arrival stamps do not advance (no line period to measure)"};
  out.period_s = period;

  double squared = 0.0;
  int64_t index = 0;
  double previous_end = 0.0;
  for (size_t r = 0; r < out.runs; ++r) {
    const size_t b = run_start[r], e = run_start[r + 1];
    const double start = mean_a[r] - period * mean_j[r];
    if (r > 0) {
      const double lost = std::round((start - previous_end) / period) - 1.0;
      if (lost > 0.0) {
        out.missing_lines += static_cast<size_t>(lost);
        index += static_cast<int64_t>(lost);
      }
    }
    for (size_t i = b; i < e; ++i) {
      const double t = start + period * static_cast<double>(i - b);
      squared += (profiles[i].stamp_s - t) * (profiles[i].stamp_s - t);
      profiles[i].stamp_s = t;
      profiles[i].line_index = index++;
    }
    previous_end = start + period * static_cast<double>(e - 1 - b);
  }
  out.jitter_s = std::sqrt(squared / n);
  return out;
}

}  // namespace leaf_probe
