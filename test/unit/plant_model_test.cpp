#include "leaf_probe/sim/plant_model.h"

#include <Eigen/Eigenvalues>

#include <gtest/gtest.h>

#include <map>

#include "leaf_probe/sim/ray_caster.h"

namespace leaf_probe {
namespace {

PlantSpec specOf(const std::string& species, unsigned seed) {
  PlantSpec spec;
  spec.species = species;
  spec.seed = seed;
  return spec;
}

struct LeafStats {
  int leaves = 0;
  double max_length = 0.0;
  double mean_length = 0.0;
};

// Leaf length = distance between the first and last midrib vertices would need the grid; instead measure each
// leaf's largest vertex-to-vertex extent (>= chord length) from the labelled triangles.
LeafStats leafStats(const PlantMesh& plant, const std::vector<SurfaceLabel>& labels) {
  LeafStats s;
  std::map<LabelId, std::vector<Eigen::Vector3f>> points;
  for (size_t i = 0; i < plant.mesh.size(); ++i) {
    const LabelId l = plant.mesh.triangle_labels[i];
    if (labels[l].kind != SurfaceKind::kLeaf) continue;
    for (int k = 0; k < 3; ++k) points[l].push_back(plant.mesh.vertices[plant.mesh.triangles[i][k]]);
  }
  for (const auto& [label, pts] : points) {
    double extent = 0.0;
    for (size_t a = 0; a < pts.size(); a += 3) {
      for (size_t b = a; b < pts.size(); b += 3) extent = std::max(extent, double((pts[a] - pts[b]).norm()));
    }
    s.max_length = std::max(s.max_length, extent);
    s.mean_length += extent;
    ++s.leaves;
  }
  if (s.leaves) s.mean_length /= s.leaves;
  return s;
}

// RMS distance of each leaf's vertices to their best-fit plane, averaged over the leaves of the plant.
double meanLeafPlaneRms(const PlantMesh& plant, const std::vector<SurfaceLabel>& labels) {
  std::map<LabelId, std::vector<Eigen::Vector3d>> points;
  for (size_t i = 0; i < plant.mesh.size(); ++i) {
    const LabelId l = plant.mesh.triangle_labels[i];
    if (labels[l].kind != SurfaceKind::kLeaf) continue;
    for (int k = 0; k < 3; ++k) points[l].push_back(plant.mesh.vertices[plant.mesh.triangles[i][k]].cast<double>());
  }
  double sum = 0.0;
  for (const auto& [label, pts] : points) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& p : pts) mean += p / pts.size();
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const auto& p : pts) cov += (p - mean) * (p - mean).transpose() / pts.size();
    sum += std::sqrt(std::max(0.0, Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvalues()[0]));
  }
  return sum / points.size();
}

TEST(PlantModelTest, LeavesCurlSoybeanFlatMaizeMost) {
  double rms[3] = {0, 0, 0};
  const char* species[3] = {"soybean", "artificial", "maize"};
  for (int s = 0; s < 3; ++s) {
    for (unsigned seed = 1; seed <= 3; ++seed) {
      std::vector<SurfaceLabel> labels;
      auto r = generatePlant(specOf(species[s], seed), 0, Isometry::Identity(), labels);
      ASSERT_TRUE(r.ok());
      rms[s] += meanLeafPlaneRms(*r, labels) / 3.0;
    }
  }
  EXPECT_LT(rms[0], 0.0015);        // soybean leaflets: roughly flat
  EXPECT_GT(rms[1], 0.0015);        // mock-up leaves curl
  EXPECT_GT(rms[2], 2.0 * rms[1]);  // long maize blades arch and twist most
}

TEST(PlantModelTest, LeavesOverlapSeenFromAbove) {
  std::vector<SurfaceLabel> labels;
  auto r = generatePlant(specOf("artificial", 11), 0, Isometry::Identity(), labels);
  ASSERT_TRUE(r.ok());
  auto caster = RayCaster::create(r->mesh);
  ASSERT_TRUE(caster.ok());
  int leaf_rays = 0, overlapped = 0;
  for (double x = -0.2; x <= 0.2; x += 0.004) {
    for (double y = -0.2; y <= 0.2; y += 0.004) {
      Eigen::Vector3f origin(static_cast<float>(x), static_cast<float>(y), 1.0f);
      const Eigen::Vector3f down(0, 0, -1);
      int first_leaf = -1;
      for (int bounce = 0; bounce < 20; ++bounce) {
        const RayHit hit = (*caster)->intersect(origin, down, 1e-4f, 10.0f);
        if (!hit.hit) break;
        origin += down * hit.distance_m;
        if (labels[hit.label].kind != SurfaceKind::kLeaf) continue;
        if (first_leaf < 0) {
          first_leaf = static_cast<int>(hit.label);
          ++leaf_rays;
        } else if (static_cast<int>(hit.label) != first_leaf) {
          ++overlapped;
          break;
        }
      }
    }
  }
  ASSERT_GT(leaf_rays, 200);
  EXPECT_GT(overlapped, leaf_rays / 20);  // at least 5% of the leaf area seen from above hides another leaf
}

TEST(PlantModelTest, UnknownSpeciesFails) {
  std::vector<SurfaceLabel> labels;
  auto r = generatePlant(specOf("fern", 1), 0, Isometry::Identity(), labels);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("fern"), std::string::npos);
}

TEST(PlantModelTest, ArtificialPlantHasPaperSizedLeaves) {
  std::vector<SurfaceLabel> labels;
  auto r = generatePlant(specOf("artificial", 7), 3, Isometry::Identity(), labels);
  ASSERT_TRUE(r.ok()) << r.error();
  const LeafStats s = leafStats(*r, labels);
  EXPECT_GE(s.leaves, 10);
  EXPECT_NEAR(s.mean_length, 0.13, 0.03);
  float top = 0.0f;
  for (const auto& v : r->mesh.vertices) top = std::max(top, v.z());
  EXPECT_NEAR(top, 0.28, 0.06);
  for (const auto& l : labels) EXPECT_EQ(l.plant, 3);
}

TEST(PlantModelTest, EveryLeafHasItsOwnLabel) {
  std::vector<SurfaceLabel> labels;
  auto r = generatePlant(specOf("soybean", 3), 0, Isometry::Identity(), labels);
  ASSERT_TRUE(r.ok());
  int leaf_labels = 0;
  for (const auto& l : labels) leaf_labels += l.kind == SurfaceKind::kLeaf;
  EXPECT_EQ(leaf_labels, r->leaf_count);
  EXPECT_EQ(r->leaf_count % 3, 0);  // trifoliate
}

TEST(PlantModelTest, MaizeLeavesAreLongAndTwisted) {
  std::vector<SurfaceLabel> labels;
  auto r = generatePlant(specOf("maize", 5), 0, Isometry::Identity(), labels);
  ASSERT_TRUE(r.ok());
  EXPECT_GT(leafStats(*r, labels).max_length, 0.25);
}

TEST(PlantModelTest, TwistRotatesTheBlade) {
  LeafShape flat;
  flat.bend_rad_per_m = 0.0;
  flat.base_elevation_rad = 0.0;
  flat.cup = 0.0;
  LeafShape twisted = flat;
  twisted.twist_rad = M_PI / 2;
  const int rows = 11, cols = 5;
  auto a = leafSurface(flat, Eigen::Vector3d::Zero(), 0.0, rows, cols);
  auto b = leafSurface(twisted, Eigen::Vector3d::Zero(), 0.0, rows, cols);
  // Flat blade: the tip row lies in z = 0. Twisted by 90 deg: the tip row spans z, not y.
  const Eigen::Vector3f flat_span = a[(rows - 1) * cols] - a[(rows - 1) * cols + cols - 1];
  const Eigen::Vector3f twisted_span = b[(rows - 1) * cols] - b[(rows - 1) * cols + cols - 1];
  EXPECT_NEAR(flat_span.z(), 0.0f, 1e-6f);
  EXPECT_NEAR(twisted_span.y(), 0.0f, 1e-6f);
  EXPECT_GT(std::abs(twisted_span.z()), 1e-4f);
  // Base row (twist 0) identical.
  EXPECT_LT((a[0] - b[0]).norm(), 1e-6f);
}

TEST(PlantModelTest, UpperSideNormalsPointUpForAFlatLeaf) {
  LeafShape flat;
  flat.bend_rad_per_m = 0.0;
  flat.base_elevation_rad = 0.0;
  flat.cup = 0.0;
  TriangleMesh mesh;
  mesh.addGrid(leafSurface(flat, Eigen::Vector3d::Zero(), 1.0, 6, 4), 6, 4, 0);
  for (size_t i = 0; i < mesh.size(); ++i) EXPECT_GT(mesh.normal(i).z(), 0.99f);
}

}  // namespace
}  // namespace leaf_probe
