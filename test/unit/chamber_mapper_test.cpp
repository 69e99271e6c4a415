#include "leaf_probe/perception/chamber_mapper.h"

#include <gtest/gtest.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "../support/synthetic_depth.h"
#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/perception/voxel_neighbours.h"
#include "leaf_probe/probing/probe_job.h"

namespace leaf_probe {
namespace {

using test::Aabb;
using test::kinectIntrinsics;
using test::lookAt;
using test::renderBoxes;

// A floor (top face z = 0) and cameras 0.9 m above it: inside the Kinect's 0.5..4.5 m range.
const Aabb kFloor{{-3.0, -3.0, -0.05}, {3.0, 3.0, 0.0}};
const Eigen::Vector3d kEyeAbove(0.0, 0.0, 0.9);
constexpr double kImageScale = 0.5;  // 256 x 212 pixels, the Kinect's field of view

double distanceToScene(const Eigen::Vector3d& p, const std::vector<Aabb>& scene) {
  double d = std::numeric_limits<double>::infinity();
  for (const Aabb& b : scene) d = std::min(d, b.surfaceDistance(p));
  return d;
}

size_t pointsInside(const ChamberMapper& mapper, const Aabb& box) {
  size_t n = 0;
  for (const Eigen::Vector3d& p : mapper.points()) n += box.contains(p);
  return n;
}

/// Kinect-like mixed pixels: wherever the depth jumps by more than `jump_mm` to the right neighbour, the pixel
/// takes a depth between both surfaces (a point in mid-air).
int addMixedPixels(DepthImage& image, int jump_mm) {
  const int w = image.intrinsics.width_px, h = image.intrinsics.height_px;
  std::vector<uint16_t> out = image.depth_mm;
  int mixed = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x + 1 < w; ++x) {
      const int a = image.depth_mm[y * w + x], b = image.depth_mm[y * w + x + 1];
      if (a == 0 || b == 0 || std::abs(a - b) <= jump_mm) continue;
      out[y * w + x] = static_cast<uint16_t>((a + b) / 2);
      ++mixed;
    }
  }
  image.depth_mm.swap(out);
  return mixed;
}

TEST(ChamberMapper, PlaneIsMappedFlatAndTheSpaceAboveItIsFree) {
  ChamberMapper mapper;
  const DepthImage image =
      renderBoxes({kFloor}, lookAt(kEyeAbove, Eigen::Vector3d::Zero()), kinectIntrinsics(kImageScale));
  auto update = mapper.addView(image, lookAt(kEyeAbove, Eigen::Vector3d::Zero()), {});
  ASSERT_TRUE(update.ok()) << update.error();
  EXPECT_EQ(update->pixels_valid, image.depth_mm.size());  // every pixel sees the floor
  EXPECT_EQ(update->flying_pixels, 0u);
  EXPECT_EQ(update->self_filtered, 0u);
  EXPECT_EQ(update->cleared, 0u);
  EXPECT_EQ(update->map_points, mapper.size());
  ASSERT_GT(mapper.size(), 10000u);
  double max_x = 0.0, max_y = 0.0;
  for (const Eigen::Vector3d& p : mapper.points()) {
    ASSERT_NEAR(p.z(), 0.0, 0.001) << p.transpose();  // depth is quantised to 1 mm along the vertical axis
    max_x = std::max(max_x, std::abs(p.x()));
    max_y = std::max(max_y, std::abs(p.y()));
    ASSERT_GT(mapper.occupancy(p), mapper.config().octomap.occupancy_threshold) << "map point in a free cell";
  }
  // 70 x 60 deg at 0.9 m: half widths 0.63 and 0.52 m (the image's x axis is base y here).
  EXPECT_NEAR(std::max(max_x, max_y), 0.9 * std::tan(35.0 * M_PI / 180.0), 0.02);
  EXPECT_NEAR(std::min(max_x, max_y), 0.9 * std::tan(30.0 * M_PI / 180.0), 0.02);
  // The rays from the camera crossed the space above the floor; nothing looked below it.
  EXPECT_GE(mapper.occupancy({0.1, 0.1, 0.45}), 0.0);
  EXPECT_LT(mapper.occupancy({0.1, 0.1, 0.45}), 0.5);
  EXPECT_EQ(mapper.occupancy({0.1, 0.1, -0.5}), -1.0);
  EXPECT_GT(mapper.occupiedCells().size(), 1000u);
}

TEST(ChamberMapper, OneViewGivesTheClassicPipelineMapPointForPoint) {
  // Drop-in for ProbeJob::mapChamber: on an empty map every inserted cell is occupied, so one view's map is the
  // 2 mm voxel grid of the filtered, back-projected, self-filtered points.
  const std::vector<Aabb> scene = {kFloor, {{0.05, -0.1, 0.0}, {0.25, 0.1, 0.3}}};
  const Isometry T_base_camera = lookAt({-0.3, 0.0, 0.9}, {0.1, 0.0, 0.0});
  DepthImage image = renderBoxes(scene, T_base_camera, kinectIntrinsics(kImageScale));
  addMixedPixels(image, 50);
  Obb known;
  known.center = {-0.4, 0.3, 0.0};
  known.half_extents_m = {0.1, 0.1, 0.1};

  ChamberMapper mapper;
  auto update = mapper.addView(image, T_base_camera, {known});
  ASSERT_TRUE(update.ok()) << update.error();
  ASSERT_GT(update->self_filtered, 0u);

  DepthImage classic = image;
  ASSERT_TRUE(filterFlyingPixels(classic, DepthFilterConfig{}).ok());
  auto projected = backProject(classic, T_base_camera);
  ASSERT_TRUE(projected.ok());
  pcl::PointCloud<pcl::PointXYZ> kept;
  for (const auto& p : *projected) {
    if (!known.contains(p.cast<double>(), ChamberMapperConfig{}.self_filter_margin_m)) {
      kept.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    }
  }
  auto expected = voxelGridSafe(kept, 0.002);
  ASSERT_TRUE(expected.ok());
  ASSERT_EQ(mapper.size(), (*expected)->size());
  auto key = [](const Eigen::Vector3f& p) { return std::make_tuple(p.x(), p.y(), p.z()); };
  std::vector<Eigen::Vector3f> ours = mapper.pointsFloat(), theirs;
  for (const auto& p : **expected) theirs.emplace_back(p.x, p.y, p.z);
  auto less = [&](const Eigen::Vector3f& a, const Eigen::Vector3f& b) { return key(a) < key(b); };
  std::sort(ours.begin(), ours.end(), less);
  std::sort(theirs.begin(), theirs.end(), less);
  for (size_t i = 0; i < ours.size(); ++i) ASSERT_LT((ours[i] - theirs[i]).norm(), 1e-6f) << i;
  EXPECT_EQ(update->inserted, kept.size());
  EXPECT_EQ(update->unconfirmed, 0u);
}

TEST(ChamberMapper, FlyingPixelsAtABoxEdgeNeverReachTheMap) {
  const Aabb box{{0.05, -0.1, 0.0}, {0.25, 0.1, 0.3}};
  const std::vector<Aabb> scene = {kFloor, box};
  const Isometry T_base_camera = lookAt({-0.3, 0.0, 0.9}, {0.1, 0.0, 0.0});
  DepthImage image = renderBoxes(scene, T_base_camera, kinectIntrinsics(kImageScale));
  const int mixed = addMixedPixels(image, 50);
  ASSERT_GT(mixed, 50);

  ChamberMapper mapper;
  auto update = mapper.addView(image, T_base_camera, {});
  ASSERT_TRUE(update.ok()) << update.error();
  EXPECT_GE(update->flying_pixels, static_cast<size_t>(mixed));
  size_t on_box_top = 0;
  for (const Eigen::Vector3d& p : mapper.points()) {
    // Voxel centroids at an edge average two faces: within a voxel diagonal of the surface.
    ASSERT_LT(distanceToScene(p, scene), 0.004) << p.transpose();
    on_box_top += std::abs(p.z() - 0.3) < 0.002;
  }
  EXPECT_GT(on_box_top, 1000u);  // 0.2 x 0.2 m seen from ~0.75 m

  // The same image without the filter (threshold above every jump) puts the mixed pixels in mid-air.
  ChamberMapperConfig unfiltered;
  unfiltered.depth_filter.max_neighbour_difference_m = 1.0;
  ChamberMapper naive(unfiltered);
  ASSERT_TRUE(naive.addView(image, T_base_camera, {}).ok());
  size_t in_air = 0;
  for (const Eigen::Vector3d& p : naive.points()) in_air += distanceToScene(p, scene) > 0.02;
  EXPECT_GT(in_air, 20u);
}

TEST(ChamberMapper, AnObjectThatMovedIsClearedByTheViewsThatSeeThroughIt) {
  const Aabb where_it_was{{0.10, -0.05, 0.0}, {0.20, 0.05, 0.25}};
  const Aabb where_it_is{{-0.25, -0.05, 0.0}, {-0.15, 0.05, 0.25}};
  const Isometry T_above = lookAt(kEyeAbove, Eigen::Vector3d::Zero());
  const Isometry T_aside = lookAt({0.05, -0.1, 0.9}, {0.0, 0.0, 0.0});
  const Aabb above_floor_was{where_it_was.min_m + Eigen::Vector3d(0, 0, 0.02), where_it_was.max_m};
  const Aabb above_floor_is{where_it_is.min_m + Eigen::Vector3d(0, 0, 0.02), where_it_is.max_m};
  const PinholeIntrinsics k = kinectIntrinsics(kImageScale);

  ChamberMapper mapper;
  ASSERT_TRUE(mapper.addView(renderBoxes({kFloor, where_it_was}, T_above, k), T_above, {}).ok());
  const size_t before = pointsInside(mapper, above_floor_was);
  ASSERT_GT(before, 500u);

  // Moved. One view that sees through the old place: one miss (0.35) does not outweigh one hit (0.7).
  auto second = mapper.addView(renderBoxes({kFloor, where_it_is}, T_aside, k), T_aside, {});
  ASSERT_TRUE(second.ok()) << second.error();
  EXPECT_GT(pointsInside(mapper, above_floor_was), before / 2);
  EXPECT_GT(pointsInside(mapper, above_floor_is), 200u);

  // A second such view clears it; the floor under it, now seen, is mapped; the object's new place stays.
  auto third = mapper.addView(renderBoxes({kFloor, where_it_is}, T_above, k), T_above, {});
  ASSERT_TRUE(third.ok()) << third.error();
  EXPECT_EQ(pointsInside(mapper, above_floor_was), 0u);
  EXPECT_GT(third->cleared, before / 2);
  EXPECT_GT(pointsInside(mapper, above_floor_is), 200u);
  EXPECT_GT(pointsInside(mapper, {{0.11, -0.04, -0.002}, {0.19, 0.04, 0.002}}), 200u);  // ~5 mm pixels
  EXPECT_LT(mapper.occupancy({0.15, 0.0, 0.2}), 0.5);
  EXPECT_EQ(mapper.stats().views, 3u);
  EXPECT_EQ(mapper.stats().cleared, second->cleared + third->cleared);
}

TEST(KinectSpace, ReadsTheMappersStreamAndRefusesAnythingElse) {
  const Aabb object{{0.10, -0.05, 0.0}, {0.20, 0.05, 0.25}};
  const Isometry T = lookAt(kEyeAbove, Eigen::Vector3d::Zero());
  ChamberMapper mapper;
  ASSERT_TRUE(mapper.addView(renderBoxes({kFloor, object}, T, kinectIntrinsics(kImageScale)), T, {}).ok());
  auto space = KinectSpace::fromOctomapBinary(mapper.octomapBinary());
  ASSERT_TRUE(space.ok()) << space.error();
  EXPECT_GT(space->leafCells(), 1000u);
  // The same verdict as the mapper's probabilities, on a column through the object and one beside it.
  for (double x : {0.15, -0.2}) {
    for (double z = -0.2; z < 0.8; z += 0.01) {
      const Eigen::Vector3d p(x, 0.0, z);
      const double occupancy = mapper.occupancy(p);
      EXPECT_EQ(space->seenFree(p), occupancy >= 0.0 && occupancy < 0.5) << p.transpose() << ": " << occupancy;
    }
  }
  EXPECT_FALSE(space->seenFree({0.15, 0.0, 0.1}));  // inside the object: never seen
  EXPECT_TRUE(space->seenFree({0.15, 0.0, 0.5}));   // above it

  auto empty = KinectSpace::fromOctomapBinary("");
  ASSERT_FALSE(empty.ok());
  EXPECT_NE(empty.error().find("empty"), std::string::npos);
  std::string truncated = mapper.octomapBinary();
  truncated.resize(truncated.size() / 2);
  EXPECT_FALSE(KinectSpace::fromOctomapBinary(truncated).ok());
  EXPECT_FALSE(KinectSpace::fromOctomapBinary("# not an octomap\n").ok());
}

TEST(ChamberMapper, RaysToSelfFilteredSurfacesClearToo) {
  // The floor is a known box (a fixed chamber part): its points never enter the map, but the rays that end on it
  // still show the space above it free, so an object that moved away is cleared.
  const Aabb object{{0.10, -0.05, 0.0}, {0.20, 0.05, 0.25}};
  Obb floor;
  floor.center = {0.0, 0.0, -0.025};
  floor.half_extents_m = {3.0, 3.0, 0.025};
  const Isometry T = lookAt(kEyeAbove, Eigen::Vector3d::Zero());
  const PinholeIntrinsics k = kinectIntrinsics(kImageScale);
  const Aabb above_margin{object.min_m + Eigen::Vector3d(0, 0, 0.04), object.max_m};

  ChamberMapper mapper;
  ASSERT_TRUE(mapper.addView(renderBoxes({kFloor, object}, T, k), T, {floor}).ok());
  ASSERT_GT(pointsInside(mapper, above_margin), 500u);
  for (const Eigen::Vector3d& p : mapper.points()) ASSERT_TRUE(object.contains(p, 0.002)) << p.transpose();
  for (int view = 0; view < 2; ++view) {
    auto update = mapper.addView(renderBoxes({kFloor}, T, k), T, {floor});
    ASSERT_TRUE(update.ok()) << update.error();
    EXPECT_EQ(update->inserted, 0u);  // only the floor is seen, and it is known
  }
  EXPECT_EQ(pointsInside(mapper, above_margin), 0u);
  EXPECT_GT(mapper.stats().cleared, 500u);
}

TEST(ChamberMapper, PointsInsideKnownBoxesAndTheirMarginAreDropped) {
  const Aabb pillar{{0.10, -0.05, 0.0}, {0.20, 0.05, 0.25}};
  const Isometry T = lookAt(kEyeAbove, Eigen::Vector3d::Zero());
  const DepthImage image = renderBoxes({kFloor, pillar}, T, kinectIntrinsics(kImageScale));
  // An oriented box (rotated 30 deg about z) around the pillar, as the robot's link boxes are.
  Obb link;
  link.center = {0.15, 0.0, 0.125};
  link.axes = Eigen::AngleAxisd(M_PI / 6.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  link.half_extents_m = {0.075, 0.075, 0.13};
  ChamberMapper mapper;
  auto update = mapper.addView(image, T, {link});
  ASSERT_TRUE(update.ok()) << update.error();
  EXPECT_GT(update->self_filtered, 1000u);
  EXPECT_EQ(update->self_filtered + update->inserted, update->pixels_valid);
  const double margin = mapper.config().self_filter_margin_m;
  for (const Eigen::Vector3d& p : mapper.points()) {
    ASSERT_FALSE(link.contains(p, margin - 0.001)) << p.transpose();
  }
  EXPECT_EQ(pointsInside(mapper, {{0.09, -0.06, 0.01}, {0.21, 0.06, 0.3}}), 0u);
  EXPECT_GT(pointsInside(mapper, {{-0.3, -0.3, -0.002}, {0.0, 0.3, 0.002}}), 5000u);  // the floor elsewhere
}

TEST(ChamberMapper, BadInputIsRefusedAndLeavesTheMapAsItWas) {
  const Isometry T = lookAt(kEyeAbove, Eigen::Vector3d::Zero());
  const DepthImage good = renderBoxes({kFloor}, T, kinectIntrinsics(kImageScale));
  ChamberMapper mapper;
  ASSERT_TRUE(mapper.addView(good, T, {}).ok());
  const size_t size = mapper.size();

  auto expectRefused = [&](const DepthImage& image, const Isometry& pose, const std::string& reason) {
    auto update = mapper.addView(image, pose, {});
    ASSERT_FALSE(update.ok());
    EXPECT_NE(update.error().find(reason), std::string::npos) << update.error();
    EXPECT_EQ(mapper.size(), size);
    EXPECT_EQ(mapper.stats().views, 1u);
  };
  DepthImage wrong_size = good;
  wrong_size.depth_mm.resize(512 * 424);
  expectRefused(wrong_size, T, "expected 256x212");
  DepthImage no_pixels = good;
  no_pixels.intrinsics.width_px = 0;
  expectRefused(no_pixels, T, "no pixels");
  Isometry nan_pose = T;
  nan_pose.translation().x() = std::nan("");
  expectRefused(good, nan_pose, "pose is not finite");
  DepthImage nan_intrinsics = good;
  nan_intrinsics.intrinsics.cx = std::nan("");
  expectRefused(nan_intrinsics, T, "intrinsics are not finite");
  DepthImage blind = good;
  std::fill(blind.depth_mm.begin(), blind.depth_mm.end(), 0);
  expectRefused(blind, T, "no valid pixel");
  DepthImage too_close = good;
  std::fill(too_close.depth_mm.begin(), too_close.depth_mm.end(), 200);  // 0.2 m: inside the Kinect's dead zone
  expectRefused(too_close, T, "no valid pixel");
}

TEST(ChamberMapper, EverythingSelfFilteredIsAnEmptyViewNotAnError) {
  const Isometry T = lookAt(kEyeAbove, Eigen::Vector3d::Zero());
  Obb everything;
  everything.half_extents_m = {5.0, 5.0, 5.0};
  ChamberMapper mapper;
  auto update = mapper.addView(renderBoxes({kFloor}, T, kinectIntrinsics(kImageScale)), T, {everything});
  ASSERT_TRUE(update.ok()) << update.error();
  EXPECT_EQ(update->inserted, 0u);
  EXPECT_TRUE(mapper.empty());
}

TEST(ChamberMapper, ClearForgetsEveryView) {
  const Isometry T = lookAt(kEyeAbove, Eigen::Vector3d::Zero());
  ChamberMapper mapper;
  ASSERT_TRUE(mapper.addView(renderBoxes({kFloor}, T, kinectIntrinsics(kImageScale)), T, {}).ok());
  ASSERT_FALSE(mapper.empty());
  mapper.clear();
  EXPECT_TRUE(mapper.empty());
  EXPECT_EQ(mapper.stats().views, 0u);
  EXPECT_EQ(mapper.occupancy({0.0, 0.0, 0.0}), -1.0);
  EXPECT_TRUE(mapper.occupiedCells().empty());
}

TEST(ChamberMapperConfig, ReadsTheJobsMappingKeysAndTheOctomapSection) {
  const YAML::Node root = YAML::Load(R"(
job:
  num_plants: 3
  mapping:
    voxel_size_m: 0.003
    self_filter_margin_m: 0.02
    depth_filter: {min_range_m: 0.6, max_range_m: 3.0, max_neighbour_difference_m: 0.03}
    views:
      - {eye_m: [0.45, 0.0, 0.75], target_m: [0.85, 0.0, -0.3]}
    octomap: {resolution_m: 0.02, hit_probability: 0.8, miss_probability: 0.3, max_range_m: 3.5}
)");
  auto config = loadChamberMapperConfig(root, "job.yaml");
  ASSERT_TRUE(config.ok()) << config.error();
  EXPECT_DOUBLE_EQ(config->map_voxel_size_m, 0.003);
  EXPECT_DOUBLE_EQ(config->self_filter_margin_m, 0.02);
  EXPECT_DOUBLE_EQ(config->depth_filter.min_range_m, 0.6);
  EXPECT_DOUBLE_EQ(config->depth_filter.max_range_m, 3.0);
  EXPECT_DOUBLE_EQ(config->depth_filter.max_neighbour_difference_m, 0.03);
  EXPECT_DOUBLE_EQ(config->octomap.resolution_m, 0.02);
  EXPECT_DOUBLE_EQ(config->octomap.hit_probability, 0.8);
  EXPECT_DOUBLE_EQ(config->octomap.miss_probability, 0.3);
  EXPECT_DOUBLE_EQ(config->octomap.max_range_m, 3.5);
  EXPECT_DOUBLE_EQ(config->octomap.occupancy_threshold, OctomapConfig{}.occupancy_threshold);
}

TEST(ChamberMapperConfig, UnknownKeysAndInconsistentValuesAreErrors) {
  auto errorFor = [](const std::string& mapping) {
    auto config = loadChamberMapperConfig(YAML::Load("job:\n  mapping:\n" + mapping), "job.yaml");
    return config.ok() ? std::string() : config.error();
  };
  EXPECT_NE(errorFor("    octomap: {resolution: 0.01}").find("unknown key 'job.mapping.octomap.resolution'"),
            std::string::npos);
  EXPECT_NE(errorFor("    voxel_size: 0.002").find("unknown key 'job.mapping.voxel_size'"), std::string::npos);
  EXPECT_NE(errorFor("    octomap: {occupancy_threshold: 0.8, hit_probability: 0.7}").find("below hit_probability"),
            std::string::npos);
  EXPECT_NE(errorFor("    depth_filter: {min_range_m: 2.0, max_range_m: 1.0}").find("less than max_range_m"),
            std::string::npos);
  EXPECT_NE(errorFor("    octomap: {resolution_m: 0}").find("resolution_m: 0 is outside"), std::string::npos);
  auto not_a_job = loadChamberMapperConfig(YAML::Load("planner: {cell_size_m: 0.04}"), "planner.yaml");
  ASSERT_FALSE(not_a_job.ok());
  EXPECT_NE(not_a_job.error().find("no 'job' section"), std::string::npos);
}

TEST(ChamberMapperConfig, TheShippedJobFileGivesTheSameMappingAsTheJobsLoader) {
  const std::string file = packageDir() + "/config/job.yaml";
  auto yaml = loadYamlFile(file);
  ASSERT_TRUE(yaml.ok()) << yaml.error();
  auto mapper = loadChamberMapperConfig(*yaml, file);
  ASSERT_TRUE(mapper.ok()) << mapper.error();
  auto job = loadProbeJobConfig(*yaml, file);
  ASSERT_TRUE(job.ok()) << job.error();
  EXPECT_EQ(mapper->map_voxel_size_m, job->mapper.map_voxel_size_m);
  EXPECT_EQ(mapper->self_filter_margin_m, job->mapper.self_filter_margin_m);
  EXPECT_EQ(mapper->depth_filter.min_range_m, job->mapper.depth_filter.min_range_m);
  EXPECT_EQ(mapper->depth_filter.max_range_m, job->mapper.depth_filter.max_range_m);
  EXPECT_EQ(mapper->depth_filter.max_neighbour_difference_m, job->mapper.depth_filter.max_neighbour_difference_m);
}

}  // namespace
}  // namespace leaf_probe
