#include "leaf_probe/sim/kinect_model.h"

#include <algorithm>
#include <cmath>

#include "leaf_probe/common/parallel.h"
#include "leaf_probe/common/yaml_config.h"

namespace leaf_probe {
namespace {
constexpr double kMmPerM = 1000.0;
constexpr double kNoiseClipSigmas = 3.0;
constexpr double kDegToRad = M_PI / 180.0;
}  // namespace

Result<KinectConfig> loadKinectConfig(const YAML::Node& node, const std::string& file) {
  KinectConfig c;
  YamlReader r(node, file, "kinect");
  r.read("width_px", c.width_px, 16, 4096);
  r.read("height_px", c.height_px, 16, 4096);
  r.read("horizontal_fov_deg", c.horizontal_fov_deg, 10.0, 170.0);
  r.read("vertical_fov_deg", c.vertical_fov_deg, 10.0, 170.0);
  r.read("min_range_m", c.min_range_m, 0.01, 10.0);
  r.read("max_range_m", c.max_range_m, 0.02, 20.0);
  r.read("noise_sigma_near_m", c.noise_sigma_near_m, 0.0, 0.1);
  r.read("noise_sigma_far_m", c.noise_sigma_far_m, 0.0, 0.1);
  r.read("flying_pixel_threshold_m", c.flying_pixel_threshold_m, 0.001, 10.0);
  r.read("flying_pixel_probability", c.flying_pixel_probability, 0.0, 1.0);
  r.read("threads", c.threads, 1, 64);
  r.read("seed", c.seed);
  if (c.min_range_m >= c.max_range_m) r.fail("max_range_m", "must exceed min_range_m");
  if (auto s = r.finish(); !s) return Error{s.error()};
  return c;
}

KinectModel::KinectModel(const KinectConfig& config, const RayCaster& caster)
    : config_(config), caster_(caster), rng_(config.seed) {
  intrinsics_.width_px = config.width_px;
  intrinsics_.height_px = config.height_px;
  intrinsics_.fx = 0.5 * config.width_px / std::tan(0.5 * config.horizontal_fov_deg * kDegToRad);
  intrinsics_.fy = 0.5 * config.height_px / std::tan(0.5 * config.vertical_fov_deg * kDegToRad);
  intrinsics_.cx = 0.5 * (config.width_px - 1);
  intrinsics_.cy = 0.5 * (config.height_px - 1);
  rays_camera_.reserve(static_cast<size_t>(config.width_px) * config.height_px);
  for (int v = 0; v < config.height_px; ++v) {
    for (int u = 0; u < config.width_px; ++u) {
      rays_camera_.emplace_back(static_cast<float>((u - intrinsics_.cx) / intrinsics_.fx),
                                static_cast<float>((v - intrinsics_.cy) / intrinsics_.fy), 1.0f);
    }
  }
}

double KinectModel::noiseSigma(double z_m) const {
  const double f = std::clamp((z_m - config_.min_range_m) / (config_.max_range_m - config_.min_range_m), 0.0, 1.0);
  return config_.noise_sigma_near_m + (config_.noise_sigma_far_m - config_.noise_sigma_near_m) * f * f;
}

DepthFrame KinectModel::renderTrue(const Isometry& T_base_camera, cv::Mat& depth_m) const {
  const int w = config_.width_px, h = config_.height_px;
  DepthFrame frame;
  frame.labels = cv::Mat(h, w, CV_32SC1, cv::Scalar(-1));
  depth_m = cv::Mat(h, w, CV_32FC1, cv::Scalar(0.0f));
  frame.depth_mm = cv::Mat(h, w, CV_16UC1, cv::Scalar(0));
  if (!T_base_camera.matrix().allFinite()) return frame;
  const Eigen::Matrix3f R = T_base_camera.linear().cast<float>();
  const Eigen::Vector3f origin = T_base_camera.translation().cast<float>();
  // Rays beyond max range along z can be longer than max_range (off-axis), hence the slack factor.
  const float t_max = static_cast<float>(config_.max_range_m * 2.0);
  // One fan of rays per image row; each row writes only its own pixels.
  const size_t workers = workerCount(static_cast<size_t>(h), config_.threads);
  std::vector<std::vector<Eigen::Vector3f>> directions(workers, std::vector<Eigen::Vector3f>(w));
  std::vector<std::vector<RayHit>> hits(workers);
  constexpr size_t kRowsPerChunk = 8;
  parallelForWorkers(
      static_cast<size_t>(h), config_.threads,
      [&](size_t worker, size_t row) {
        const int v = static_cast<int>(row);
        std::vector<Eigen::Vector3f>& dirs = directions[worker];
        std::vector<RayHit>& row_hits = hits[worker];
        for (int u = 0; u < w; ++u) dirs[u] = R * rays_camera_[static_cast<size_t>(v) * w + u];
        caster_.intersectFan(origin, dirs, 0.0f, t_max, row_hits);
        float* depth_row = depth_m.ptr<float>(v);
        int* label_row = frame.labels.ptr<int>(v);
        for (int u = 0; u < w; ++u) {
          if (!row_hits[u].hit) continue;
          const float z = row_hits[u].distance_m / rays_camera_[static_cast<size_t>(v) * w + u].norm();
          label_row[u] = static_cast<int>(row_hits[u].label);
          if (z >= config_.min_range_m && z <= config_.max_range_m) depth_row[u] = z;
        }
      },
      kRowsPerChunk);
  return frame;
}

DepthFrame KinectModel::render(const Isometry& T_base_camera) {
  cv::Mat depth_m;
  DepthFrame frame = renderTrue(T_base_camera, depth_m);
  const int w = config_.width_px, h = config_.height_px;
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  static const int kDu[4] = {1, -1, 0, 0};
  static const int kDv[4] = {0, 0, 1, -1};
  for (int v = 0; v < h; ++v) {
    const float* row = depth_m.ptr<float>(v);
    uint16_t* out = frame.depth_mm.ptr<uint16_t>(v);
    for (int u = 0; u < w; ++u) {
      double z = row[u];
      if (z <= 0.0) continue;
      // Mixed pixels: a time-of-flight pixel straddling an edge integrates both surfaces.
      double far_jump = 0.0;
      for (int k = 0; k < 4; ++k) {
        const int uu = u + kDu[k], vv = v + kDv[k];
        if (uu < 0 || vv < 0 || uu >= w || vv >= h) continue;
        const float zn = depth_m.at<float>(vv, uu);
        if (zn > 0.0f && std::abs(zn - z) > std::abs(far_jump)) far_jump = zn - z;
      }
      if (std::abs(far_jump) > config_.flying_pixel_threshold_m && uniform(rng_) < config_.flying_pixel_probability) {
        z += uniform(rng_) * far_jump;
      }
      const double sigma = noiseSigma(z);
      z += sigma * std::clamp(gauss(rng_), -kNoiseClipSigmas, kNoiseClipSigmas) + depth_bias_m_;
      if (z < config_.min_range_m || z > config_.max_range_m) continue;
      out[u] = static_cast<uint16_t>(std::lround(z * kMmPerM));
    }
  }
  return frame;
}

}  // namespace leaf_probe
