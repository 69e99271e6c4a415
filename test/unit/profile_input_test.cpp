// Profiles as drivers deliver them: any packed point layout, and stamps taken on arrival (perception/profile_input.h).
#include "leaf_probe/perception/profile_input.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>

namespace leaf_probe {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

template <typename T>
void put(std::vector<uint8_t>& data, size_t at, T value, bool big_endian = false) {
  uint8_t bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  if (big_endian) std::reverse(bytes, bytes + sizeof(T));
  std::memcpy(data.data() + at, bytes, sizeof(T));
}

// keyence_experimental's cloud: pcl::PointXYZ, 16 bytes a point (x, y, z, padding), y = 0, +Inf z out of range.
TEST(DecodeProfilePoints, ReadsPclPointXyzWithPaddingAndInfiniteOutOfRange) {
  PointBufferLayout layout;
  layout.x = {0, PointScalar::kFloat32};
  layout.y = {4, PointScalar::kFloat32};
  layout.z = {8, PointScalar::kFloat32};
  layout.point_step = 16;
  layout.width = 5;
  layout.height = 1;
  layout.row_step = 80;
  std::vector<uint8_t> data(80, 0xAB);  // padding bytes hold garbage
  for (size_t i = 0; i < 5; ++i) {
    put(data, i * 16 + 0, 0.01f * i);
    put(data, i * 16 + 4, 0.0f);
    put(data, i * 16 + 8, i == 1 || i == 3 ? kInf : 0.2f + 0.001f * i);
  }
  auto decoded = decodeProfilePoints(data.data(), data.size(), layout);
  ASSERT_TRUE(decoded) << decoded.error();
  ASSERT_EQ(decoded->points.size(), 3u);
  EXPECT_EQ(decoded->invalid_points, 2u);
  EXPECT_FLOAT_EQ(decoded->points[1].x(), 0.02f);
  EXPECT_FLOAT_EQ(decoded->points[1].z(), 0.202f);
  EXPECT_FLOAT_EQ(decoded->points[2].x(), 0.04f);
}

// float64 fields in another order, rows padded past width * point_step, two rows, big-endian data, NaN invalid.
TEST(DecodeProfilePoints, ReadsFloat64BigEndianRowsWithPadding) {
  PointBufferLayout layout;
  layout.z = {0, PointScalar::kFloat64};
  layout.x = {8, PointScalar::kFloat64};
  layout.y = {20, PointScalar::kFloat32};  // mixed types: an intensity field sits at 16
  layout.point_step = 24;
  layout.width = 3;
  layout.height = 2;
  layout.row_step = 3 * 24 + 8;
  layout.big_endian = true;
  std::vector<uint8_t> data(layout.row_step * 2, 0);
  for (size_t row = 0; row < 2; ++row) {
    for (size_t col = 0; col < 3; ++col) {
      const size_t at = row * layout.row_step + col * 24;
      const bool invalid = row == 1 && col == 2;
      put(data, at + 0, invalid ? std::numeric_limits<double>::quiet_NaN() : 0.3 + 0.1 * row, true);
      put(data, at + 8, 0.001 * col, true);
      put(data, at + 20, -0.5f, true);
    }
  }
  auto decoded = decodeProfilePoints(data.data(), data.size(), layout);
  ASSERT_TRUE(decoded) << decoded.error();
  ASSERT_EQ(decoded->points.size(), 5u);
  EXPECT_EQ(decoded->invalid_points, 1u);
  EXPECT_FLOAT_EQ(decoded->points[4].z(), 0.4f);
  EXPECT_FLOAT_EQ(decoded->points[4].x(), 0.001f);
  EXPECT_FLOAT_EQ(decoded->points[4].y(), -0.5f);
}

TEST(DecodeProfilePoints, RefusesLayoutsTheBufferCannotHold) {
  PointBufferLayout layout;
  layout.x = {0, PointScalar::kFloat32};
  layout.y = {4, PointScalar::kFloat32};
  layout.z = {8, PointScalar::kFloat64};  // 8 + 8 > 12
  layout.point_step = 12;
  layout.width = 2;
  layout.height = 1;
  layout.row_step = 24;
  std::vector<uint8_t> data(24, 0);
  auto past_point = decodeProfilePoints(data.data(), data.size(), layout);
  ASSERT_FALSE(past_point);
  EXPECT_NE(past_point.error().find("field z"), std::string::npos) << past_point.error();

  layout.z = {8, PointScalar::kFloat32};
  layout.row_step = 20;
  auto short_row = decodeProfilePoints(data.data(), data.size(), layout);
  ASSERT_FALSE(short_row);
  EXPECT_NE(short_row.error().find("row_step"), std::string::npos) << short_row.error();

  layout.row_step = 24;
  auto short_data = decodeProfilePoints(data.data(), 23, layout);
  ASSERT_FALSE(short_data);
  EXPECT_NE(short_data.error().find("23 bytes"), std::string::npos) << short_data.error();

  layout.width = 0;
  auto empty = decodeProfilePoints(nullptr, 0, layout);
  ASSERT_TRUE(empty);
  EXPECT_TRUE(empty->points.empty());
}

// A driver polling a 2 kHz sensor every other line (1 ms) and stamping on arrival 8 +- 3 ms late, in order.
struct ArrivalStream {
  std::vector<double> taken_s;
  std::vector<ScanProfile> profiles;
};

ArrivalStream arrivalStream(size_t lines, double period_s, double latency_s, double jitter_s, unsigned seed,
                            size_t lost_from = 0, size_t lost_to = 0) {
  ArrivalStream stream;
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  double last = 0.0;
  for (size_t i = 0; i < lines; ++i) {
    if (i >= lost_from && i < lost_to) continue;
    const double taken = 100.0 + period_s * i;
    last = std::max(last + 1e-6, taken + std::max(0.0005, latency_s + jitter_s * noise(rng)));
    ScanProfile p;
    p.stamp_s = last;
    stream.taken_s.push_back(taken);
    stream.profiles.push_back(p);
  }
  return stream;
}

double spread(const std::vector<double>& v) {
  double mean = 0.0;
  for (double x : v) mean += x;
  mean /= v.size();
  double sq = 0.0;
  for (double x : v) sq += (x - mean) * (x - mean);
  return std::sqrt(sq / v.size());
}

TEST(RetimeArrivalStamps, TakesTheJitterOutAndKeepsTheLatencyForTheOffset) {
  constexpr double kPeriod = 0.001;
  ArrivalStream stream = arrivalStream(1200, kPeriod, 0.008, 0.003, 3);
  std::vector<double> raw_error, retimed_error;
  for (size_t i = 0; i < stream.profiles.size(); ++i)
    raw_error.push_back(stream.profiles[i].stamp_s - stream.taken_s[i]);
  auto fit = retimeArrivalStamps(stream.profiles);
  ASSERT_TRUE(fit) << fit.error();
  for (size_t i = 0; i < stream.profiles.size(); ++i) {
    retimed_error.push_back(stream.profiles[i].stamp_s - stream.taken_s[i]);
    EXPECT_EQ(stream.profiles[i].line_index, static_cast<int64_t>(i));
  }
  EXPECT_EQ(fit->runs, 1u);
  EXPECT_EQ(fit->missing_lines, 0u);
  EXPECT_NEAR(fit->period_s, kPeriod, 0.005 * kPeriod);
  EXPECT_GT(spread(raw_error), 0.002);  // the stream is as uneven as the driver
  EXPECT_NEAR(fit->jitter_s, spread(raw_error), 0.3 * spread(raw_error));
  // What stays is a constant: the latency the time-offset calibration takes (the mean of the stamps is kept).
  EXPECT_LT(spread(retimed_error), 0.3e-3) << "raw " << spread(raw_error);
  double mean_retimed = 0.0, mean_raw = 0.0;
  for (size_t i = 0; i < raw_error.size(); ++i) {
    mean_retimed += retimed_error[i] / raw_error.size();
    mean_raw += raw_error[i] / raw_error.size();
  }
  EXPECT_NEAR(mean_retimed, mean_raw, 1e-6);
}

TEST(RetimeArrivalStamps, CountsTheLinesOfADeliveryStallAndKeepsBothRunsOnTime) {
  constexpr double kPeriod = 0.001;
  ArrivalStream stream = arrivalStream(1500, kPeriod, 0.008, 0.003, 5, 600, 700);
  ASSERT_EQ(stream.profiles.size(), 1400u);
  auto fit = retimeArrivalStamps(stream.profiles);
  ASSERT_TRUE(fit) << fit.error();
  EXPECT_EQ(fit->runs, 2u);
  EXPECT_NEAR(static_cast<double>(fit->missing_lines), 100.0, 2.0);
  EXPECT_NEAR(static_cast<double>(stream.profiles.back().line_index), 1499.0, 2.0);
  std::vector<double> error;
  for (size_t i = 0; i < stream.profiles.size(); ++i) error.push_back(stream.profiles[i].stamp_s - stream.taken_s[i]);
  EXPECT_LT(spread(error), 0.5e-3);
}

TEST(RetimeArrivalStamps, RefusesStampsThatGoBackwardsAndKeepsTooFewLines) {
  std::vector<ScanProfile> back(20);
  for (size_t i = 0; i < back.size(); ++i) back[i].stamp_s = 1.0 + 0.001 * i;
  back[10].stamp_s = 0.5;
  auto refused = retimeArrivalStamps(back);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().find("backwards"), std::string::npos) << refused.error();

  std::vector<ScanProfile> few(3);
  for (size_t i = 0; i < few.size(); ++i) few[i].stamp_s = 1.0 + 0.0013 * i * i;
  auto kept = retimeArrivalStamps(few);
  ASSERT_TRUE(kept) << kept.error();
  EXPECT_EQ(kept->period_s, 0.0);
  EXPECT_DOUBLE_EQ(few[2].stamp_s, 1.0 + 0.0052);

  std::vector<ScanProfile> still(20);
  for (auto& p : still) p.stamp_s = 2.0;
  EXPECT_FALSE(retimeArrivalStamps(still));
}

}  // namespace
}  // namespace leaf_probe
