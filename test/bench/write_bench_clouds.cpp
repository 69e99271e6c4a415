// Writes the clouds of scripts/bench/segment_leaves_vs_pcl (binary PCD, metres): a synthetic maize-like plant in its
// pot at 1 mm (as the sweep assembler delivers it) and a phone-photogrammetry-like potted maize (2.4 mm, 1 mm noise).
//   write_bench_clouds <directory>
#include <pcl/io/pcd_io.h>

#include <iostream>
#include <string>

#include "../support/synthetic_plant.h"
#include "../support/synthetic_scan.h"
#include "leaf_probe/perception/voxel_neighbours.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: write_bench_clouds <directory>\n";
    return 2;
  }
  const std::string dir = argv[1];
  leaf_probe::test::SyntheticPlantOptions plant;
  plant.seed = 3;
  plant.narrow_leaves = 6;
  plant.broad_leaves = 0;
  plant.spacing_m = 0.001;
  const auto cloud = leaf_probe::voxelGridFast(leaf_probe::test::makeSyntheticPlant(plant).cloud, 0.001);
  leaf_probe::test::ScanSceneOptions scan;
  scan.seed = 7;
  const auto photo = leaf_probe::test::makeScanScene(scan).cloud;
  if (pcl::io::savePCDFileBinary(dir + "/plant_1mm.pcd", *cloud) != 0 ||
      pcl::io::savePCDFileBinary(dir + "/maize_photogrammetry.pcd", photo) != 0) {
    return 1;
  }
  std::cout << dir << "/plant_1mm.pcd: " << cloud->size() << " points; " << dir
            << "/maize_photogrammetry.pcd: " << photo.size() << " points\n";
  return 0;
}
