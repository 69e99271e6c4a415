// Hand-eye view planning: candidate views see the whole board, the selected set is better conditioned than random
// sets of the same size from the same pool, and recovers a known mount under paper-like noise within the issue's
// figures (0.5 mm, 0.1 deg) where random sets do worse; the fixed and excluded views are respected.
#include "leaf_probe/calibration/handeye_views.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <random>

namespace leaf_probe {
namespace {

constexpr double kDeg = M_PI / 180.0;

Isometry pose(const Eigen::Vector3d& t, const Eigen::Vector3d& axis, double angle) {
  Isometry T = Isometry::Identity();
  T.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  T.translation() = t;
  return T;
}

// A world unlike the shipped one: another board pose, another mount.
const Isometry kMount = pose({0.071, -0.012, 0.094}, {0.7, -0.2, 1.0}, 2.3 * kDeg);
const Isometry kTarget = pose({0.7, 0.35, -0.3}, {1.0, 0.3, 0.0}, 20.0 * kDeg);
const ChessboardSpec kSpec{9, 6, 0.04};  // the shipped board (another pose)

PinholeIntrinsics intrinsics() {
  PinholeIntrinsics k;
  k.width_px = 512;
  k.height_px = 424;
  k.fx = k.fy = 366.0;
  k.cx = 258.0;
  k.cy = 206.0;
  return k;
}

std::vector<Isometry> flangesOf(const std::vector<Isometry>& cameras) {
  std::vector<Isometry> out;
  for (const Isometry& T : cameras) out.push_back(T * kMount.inverse());
  return out;
}

std::vector<Isometry> subset(const std::vector<Isometry>& all, const std::vector<size_t>& index) {
  std::vector<Isometry> out;
  for (size_t i : index) out.push_back(all[i]);
  return out;
}

Isometry perturbed(const Isometry& T, double sigma_m, double sigma_rad, std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Isometry out = T;
  out.translation() += sigma_m * Eigen::Vector3d(n(rng), n(rng), n(rng));
  const Eigen::Vector3d w(sigma_rad * n(rng), sigma_rad * n(rng), sigma_rad * n(rng));
  if (w.norm() > 0.0) out.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() * out.linear();
  return out;
}

/// Paper-like noise: the board pose from its corners in a 512 x 424 ToF intensity image, each corner 0.1 px off
/// (sigma; OpenCV's sub-pixel corners on the simulated image fit to 0.07 px RMS), through solvePnP; the flange pose
/// from the encoders (0.05 mm, 0.005 deg).
constexpr double kCornerSigmaPx = 0.1;
struct Error2 {
  double mm, deg;
};
Isometry boardPoseFromNoisyCorners(const Isometry& T_camera_target, double sigma_px, std::mt19937& rng) {
  const PinholeIntrinsics k = intrinsics();
  const cv::Mat K = (cv::Mat_<double>(3, 3) << k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0);
  std::vector<cv::Point3f> object;
  std::vector<cv::Point2f> image;
  std::normal_distribution<double> n(0.0, sigma_px);
  for (int j = 0; j < kSpec.inner_rows; ++j) {
    for (int i = 0; i < kSpec.inner_cols; ++i) {
      const Eigen::Vector3d p(i * kSpec.square_m, j * kSpec.square_m, 0.0);
      const Eigen::Vector3d c = T_camera_target * p;
      object.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.0f);
      image.emplace_back(static_cast<float>(k.fx * c.x() / c.z() + k.cx + n(rng)),
                         static_cast<float>(k.fy * c.y() / c.z() + k.cy + n(rng)));
    }
  }
  cv::Mat rvec, tvec;
  EXPECT_TRUE(cv::solvePnP(object, image, K, cv::noArray(), rvec, tvec));
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Isometry out = Isometry::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out.linear()(r, c) = R.at<double>(r, c);
    out.translation()(r) = tvec.at<double>(r);
  }
  return out;
}

Error2 solveWithNoise(const std::vector<Isometry>& flanges, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<HandEyeSample> samples;
  for (const Isometry& F : flanges) {
    HandEyeSample s;
    s.T_base_flange = perturbed(F, 5e-5, 0.005 * kDeg, rng);
    s.T_camera_target = boardPoseFromNoisyCorners((F * kMount).inverse() * kTarget, kCornerSigmaPx, rng);
    samples.push_back(s);
  }
  auto r = calibrateHandEyePark(samples);
  EXPECT_TRUE(r.ok()) << r.error();
  if (!r) return {1e9, 1e9};
  return {(r->T_flange_camera.translation() - kMount.translation()).norm() * 1e3,
          Eigen::AngleAxisd(r->T_flange_camera.linear().transpose() * kMount.linear()).angle() / kDeg};
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

TEST(HandEyeViews, CandidatesSeeTheWholeBoardFromTheRanges) {
  const PinholeIntrinsics k = intrinsics();
  HandEyeViewRanges ranges;
  const auto views = handEyeCandidateViews(kSpec, kTarget, k, ranges, 200, 11);
  ASSERT_EQ(views.size(), 200u);
  const double sq = kSpec.square_m;
  const Eigen::Vector3d centre =
      kTarget * Eigen::Vector3d((kSpec.inner_cols - 1) * sq / 2, (kSpec.inner_rows - 1) * sq / 2, 0.0);
  for (const Isometry& T : views) {
    const double d = (T.translation() - centre).norm();
    EXPECT_GE(d, ranges.min_distance_m - 0.06);
    EXPECT_LE(d, ranges.max_distance_m + 0.06);
    const double tilt = std::acos((T.translation() - centre).normalized().dot(kTarget.linear().col(2))) / kDeg;
    EXPECT_LE(tilt, ranges.max_tilt_deg + 0.01);
    for (double x : {-2.0 * sq, (kSpec.inner_cols + 1) * sq}) {
      for (double y : {-2.0 * sq, (kSpec.inner_rows + 1) * sq}) {
        const Eigen::Vector3d c = T.inverse() * (kTarget * Eigen::Vector3d(x, y, 0.0));
        ASSERT_GT(c.z(), 0.0);
        const double u = k.fx * c.x() / c.z() + k.cx, v = k.fy * c.y() / c.z() + k.cy;
        EXPECT_GE(u, ranges.image_margin_px);
        EXPECT_LE(u, k.width_px - ranges.image_margin_px);
        EXPECT_GE(v, ranges.image_margin_px);
        EXPECT_LE(v, k.height_px - ranges.image_margin_px);
      }
    }
  }
  // Too tight a margin for the board: none.
  ranges.image_margin_px = 200.0;
  EXPECT_TRUE(handEyeCandidateViews(kSpec, kTarget, k, ranges, 20, 11).empty());
}

TEST(HandEyeViews, SelectionIsBetterConditionedThanRandomSets) {
  const auto flanges = flangesOf(handEyeCandidateViews(kSpec, kTarget, intrinsics(), {}, 250, 5));
  const auto chosen = selectHandEyeViews(flanges, 15);
  ASSERT_EQ(chosen.size(), 15u);
  const double selected = handEyeConditioning(subset(flanges, chosen));
  std::mt19937 rng(9);
  std::vector<size_t> all(flanges.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = i;
  double best_random = 0.0;
  for (int trial = 0; trial < 200; ++trial) {
    std::shuffle(all.begin(), all.end(), rng);
    best_random = std::max(best_random, handEyeConditioning(subset(flanges, {all.begin(), all.begin() + 15})));
  }
  EXPECT_GT(selected, 1.2 * best_random) << "selected " << selected << ", best of 200 random sets " << best_random;
}

TEST(HandEyeViews, SelectedSetRecoversAKnownMountUnderPaperLikeNoise) {
  std::vector<double> selected_mm, selected_deg, random_mm;
  for (unsigned seed = 1; seed <= 9; ++seed) {
    const auto flanges = flangesOf(handEyeCandidateViews(kSpec, kTarget, intrinsics(), {}, 250, seed));
    const auto chosen = selectHandEyeViews(flanges, 15);
    ASSERT_EQ(chosen.size(), 15u);
    const Error2 e = solveWithNoise(subset(flanges, chosen), 100 + seed);
    selected_mm.push_back(e.mm);
    selected_deg.push_back(e.deg);
    std::vector<size_t> first(15);
    for (size_t i = 0; i < 15; ++i) first[i] = i;  // the candidates are in random order: a random set
    random_mm.push_back(solveWithNoise(subset(flanges, first), 100 + seed).mm);
  }
  std::printf("selected: median %.3f mm (max %.3f), %.4f deg; random sets: median %.3f mm\n", median(selected_mm),
              *std::max_element(selected_mm.begin(), selected_mm.end()), median(selected_deg), median(random_mm));
  EXPECT_LE(median(selected_mm), 0.5);
  EXPECT_LE(*std::max_element(selected_deg.begin(), selected_deg.end()), 0.1);
  EXPECT_LT(median(selected_mm), median(random_mm));
}

TEST(HandEyeViews, FixedViewsStayAndExcludedOnesAreNotTaken) {
  const auto flanges = flangesOf(handEyeCandidateViews(kSpec, kTarget, intrinsics(), {}, 60, 3));
  std::vector<bool> excluded(flanges.size(), false);
  excluded[7] = excluded[8] = true;
  const auto chosen = selectHandEyeViews(flanges, 10, {4, 2}, excluded);
  ASSERT_EQ(chosen.size(), 10u);
  EXPECT_EQ(chosen[0], 4u);
  EXPECT_EQ(chosen[1], 2u);
  for (size_t i : chosen) {
    EXPECT_FALSE(excluded[i]) << i;
    EXPECT_EQ(std::count(chosen.begin(), chosen.end(), i), 1);
  }
  // Not enough candidates: all there are.
  EXPECT_EQ(selectHandEyeViews(std::vector<Isometry>(flanges.begin(), flanges.begin() + 5), 10).size(), 5u);
}

TEST(HandEyeViews, AnObjectOnTheSightLinesHidesTheBoard) {
  const double sq = kSpec.square_m;
  const Eigen::Vector3d centre =
      kTarget * Eigen::Vector3d((kSpec.inner_cols - 1) * sq / 2, (kSpec.inner_rows - 1) * sq / 2, 0.0);
  Isometry camera = Isometry::Identity();
  camera.translation() = centre + 0.7 * kTarget.linear().col(2);
  // A small plate half way, across the line of sight; then the same plate 0.4 m to the side.
  std::vector<Eigen::Vector3d> plate, aside;
  const Eigen::Vector3d mid = 0.5 * (centre + camera.translation());
  for (int i = -3; i <= 3; ++i) {
    for (int j = -3; j <= 3; ++j) {
      const Eigen::Vector3d p = mid + 0.01 * i * kTarget.linear().col(0) + 0.01 * j * kTarget.linear().col(1);
      plate.push_back(p);
      aside.push_back(p + 0.4 * kTarget.linear().col(0));
    }
  }
  EXPECT_TRUE(handEyeViewOccluded(kSpec, kTarget, camera, plate, 0.02));
  EXPECT_FALSE(handEyeViewOccluded(kSpec, kTarget, camera, aside, 0.02));
  // Points on the board itself do not hide it.
  EXPECT_FALSE(handEyeViewOccluded(kSpec, kTarget, camera, {centre}, 0.02));
}

TEST(HandEyeViews, RotationsAboutOneAxisAreIllConditionedAndWarnedAbout) {
  std::vector<HandEyeSample> samples;
  std::vector<Isometry> flanges;
  for (int i = 0; i < 10; ++i) {
    const Isometry F = pose({0.5 + 0.02 * i, 0.1, 0.4}, Eigen::Vector3d::UnitZ(), (10.0 * i - 45.0) * kDeg);
    flanges.push_back(F);
    samples.push_back({F, (F * kMount).inverse() * kTarget});
  }
  EXPECT_LT(handEyeConditioning(flanges), 1e-9);
  auto r = calibrateHandEyePark(samples);
  if (r.ok()) {
    bool warned = false;
    for (const auto& w : r->warnings) warned |= w.find("poorly conditioned") != std::string::npos;
    EXPECT_TRUE(warned);
  }
}

}  // namespace
}  // namespace leaf_probe
