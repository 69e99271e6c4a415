// Writes the clouds of scripts/bench/segment_leaves_vs_pcl (binary PCD, metres): a synthetic maize-like plant in its
// pot at 1 mm (as the sweep assembler delivers it), a phone-photogrammetry-like potted maize (2.4 mm, 1 mm noise),
// and ~30k-point plants unlike those (unseen_*.pcd: other seeds, leaf counts and shapes, broad- and strap-leaved,
// 0.8..1.2 mm spacing, each in its pot), made here at bench time so that no large file is committed.
//   write_bench_clouds <directory>
#include <pcl/io/pcd_io.h>

#include <iostream>
#include <string>
#include <vector>

#include "../support/synthetic_plant.h"
#include "../support/synthetic_scan.h"
#include "leaf_probe/perception/voxel_neighbours.h"

namespace {

using leaf_probe::test::ScanSceneOptions;
using leaf_probe::test::SyntheticPlantOptions;

struct UnseenCloud {
  std::string name;
  pcl::PointCloud<pcl::PointXYZ> cloud;
};

// Plants with broad (~8 x 6 cm) and narrow leaves, sampled at `spacing_m` (the profilometer's top view).
UnseenCloud mixedPlant(const std::string& name, unsigned seed, int narrow, int broad, double spacing_m) {
  SyntheticPlantOptions o;
  o.seed = seed;
  o.narrow_leaves = narrow;
  o.broad_leaves = broad;
  o.spacing_m = spacing_m;
  o.noise_m = 2e-5;
  o.pot_centre = Eigen::Vector3d(0.6, 0.2, -0.3);
  o.canopy_top_m = -0.1;
  return {name, *leaf_probe::voxelGridFast(leaf_probe::test::makeSyntheticPlant(o).cloud, spacing_m)};
}

// Strap-leaved (long narrow blades) top-view scans with a torus pot rim, a stake and a thick stem.
UnseenCloud strapPlant(const std::string& name, unsigned seed, int leaves, double spacing_m, double length_m,
                       double width_m) {
  ScanSceneOptions o;
  o.seed = seed;
  o.photogrammetry = false;
  o.spacing_m = spacing_m;
  o.noise_m = 2e-5;
  o.leaves = leaves;
  o.leaf_length_min_m = 0.8 * length_m;
  o.leaf_length_max_m = 1.2 * length_m;
  o.leaf_width_min_m = 0.8 * width_m;
  o.leaf_width_max_m = 1.2 * width_m;
  o.pot_centre = Eigen::Vector3d(-0.2, 0.4, 0.05 * seed);
  o.pot_radius_m = 0.07;
  o.stem_radius_m = 0.006;
  return {name, leaf_probe::test::makeScanScene(o).cloud};
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: write_bench_clouds <directory>\n";
    return 2;
  }
  const std::string dir = argv[1];
  SyntheticPlantOptions plant;
  plant.seed = 3;
  plant.narrow_leaves = 6;
  plant.broad_leaves = 0;
  plant.spacing_m = 0.001;
  const auto cloud = leaf_probe::voxelGridFast(leaf_probe::test::makeSyntheticPlant(plant).cloud, 0.001);
  ScanSceneOptions scan;
  scan.seed = 7;
  const auto photo = leaf_probe::test::makeScanScene(scan).cloud;
  if (pcl::io::savePCDFileBinary(dir + "/plant_1mm.pcd", *cloud) != 0 ||
      pcl::io::savePCDFileBinary(dir + "/maize_photogrammetry.pcd", photo) != 0) {
    return 1;
  }
  std::cout << dir << "/plant_1mm.pcd: " << cloud->size() << " points; " << dir
            << "/maize_photogrammetry.pcd: " << photo.size() << " points\n";
  const std::vector<UnseenCloud> unseen = {
      mixedPlant("unseen_broad_1.4mm", 11, 1, 4, 0.0014),
      mixedPlant("unseen_mixed_1.3mm", 23, 3, 2, 0.0013),
      strapPlant("unseen_strap", 5, 5, 0.001, 0.16, 0.025),
      strapPlant("unseen_strap_1.2mm", 9, 7, 0.0012, 0.2, 0.035),
  };
  for (const auto& u : unseen) {
    if (pcl::io::savePCDFileBinary(dir + "/" + u.name + ".pcd", u.cloud) != 0) return 1;
    std::cout << dir << "/" << u.name << ".pcd: " << u.cloud.size() << " points\n";
  }
  return 0;
}
