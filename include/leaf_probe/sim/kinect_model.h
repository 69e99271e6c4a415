// Simulated Kinect V2 depth camera (the `sd` stream of iai_kinect2): a pinhole depth image rendered by ray casting,
// with range-dependent noise and flying pixels at depth discontinuities, quantised to 16-bit millimetres.
// Camera frame: kinect2_ir_optical_frame (x right, y down, z forward). ROS-free.
#pragma once

#include <opencv2/core.hpp>
#include <random>

#include "leaf_probe/common/camera.h"
#include "leaf_probe/common/result.h"
#include "leaf_probe/sim/ray_caster.h"

namespace YAML {
class Node;
}

namespace leaf_probe {

struct KinectConfig {
  int width_px = 512;
  int height_px = 424;
  double horizontal_fov_deg = 70.0;
  double vertical_fov_deg = 60.0;
  double min_range_m = 0.5;
  double max_range_m = 4.5;
  double noise_sigma_near_m = 0.0015;      // axial noise at min range
  double noise_sigma_far_m = 0.01;         // at max range; clipped at 3 sigma, so errors reach ~0.03 m there
  double flying_pixel_threshold_m = 0.04;  // depth jump to a 4-neighbour that makes a pixel "mixed"
  double flying_pixel_probability = 0.6;   // chance that such an edge pixel takes a mixed depth
  int threads = 2;
  unsigned seed = 1;
};

Result<KinectConfig> loadKinectConfig(const YAML::Node& node, const std::string& file);

struct DepthFrame {
  cv::Mat depth_mm;  // CV_16UC1, 0 = no measurement
  cv::Mat labels;    // CV_32SC1, label id of the true surface, -1 where nothing was hit (before noise)
};

class KinectModel {
 public:
  KinectModel(const KinectConfig& config, const RayCaster& caster);

  PinholeIntrinsics intrinsics() const { return intrinsics_; }
  /// Renders one frame seen from T_base_camera (optical frame). Bad poses give an all-zero image.
  DepthFrame render(const Isometry& T_base_camera);
  /// Noise-free depth (metres along optical z, 0 = none) and labels: the ground truth behind render().
  DepthFrame renderTrue(const Isometry& T_base_camera, cv::Mat& depth_m) const;

  const KinectConfig& config() const { return config_; }
  /// A systematic time-of-flight offset: every measured depth reads this much too far (world error source).
  void setDepthBias(double bias_m) { depth_bias_m_ = bias_m; }

 private:
  double noiseSigma(double z_m) const;

  KinectConfig config_;
  const RayCaster& caster_;
  PinholeIntrinsics intrinsics_;
  std::vector<Eigen::Vector3f> rays_camera_;  // per pixel, unnormalised with z = 1
  std::mt19937 rng_;
  double depth_bias_m_ = 0.0;
};

}  // namespace leaf_probe
