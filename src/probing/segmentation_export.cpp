#include "leaf_probe/probing/segmentation_export.h"

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>

namespace leaf_probe {

Status writeSegmentCloud(const std::string& path, const LeafSegmentation& s) {
  const size_t n = s.cloud ? s.cloud->size() : 0;
  if (s.labels.size() != n) {
    return Error{path + ": " + std::to_string(s.labels.size()) + " labels for " + std::to_string(n) + " points"};
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return Error{path + ": cannot write"};
  out << "# .PCD v0.7 - leaf_probe leaf segmentation (segment -1: rejected)\n"
      << "VERSION 0.7\nFIELDS x y z segment\nSIZE 4 4 4 4\nTYPE F F F I\nCOUNT 1 1 1 1\n"
      << "WIDTH " << n << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n << "\nDATA binary\n";
  std::vector<char> data(n * 16);
  for (size_t i = 0; i < n; ++i) {
    const auto& p = (*s.cloud)[i];
    const float xyz[3] = {p.x, p.y, p.z};
    const int32_t label = static_cast<int32_t>(s.labels[i]);
    std::memcpy(&data[i * 16], xyz, sizeof(xyz));
    std::memcpy(&data[i * 16 + 12], &label, sizeof(label));
  }
  out.write(data.data(), static_cast<std::streamsize>(data.size()));
  if (!out) return Error{path + ": write failed"};
  return Status::Ok();
}

Status writeLeafSegmentations(const std::string& dir, const std::vector<PlantSegmentation>& plants) {
  const std::filesystem::path folder(dir);
  std::ofstream segments(folder / "segments.csv", std::ios::trunc);
  std::ofstream candidates(folder / "candidates.csv", std::ios::trunc);
  if (!segments) return Error{(folder / "segments.csv").string() + ": cannot write"};
  if (!candidates) return Error{(folder / "candidates.csv").string() + ": cannot write"};
  segments << std::setprecision(9) << "plant,segment,points,area_m2,centroid_x_m,centroid_y_m,centroid_z_m\n";
  candidates << std::setprecision(9)
             << "plant,segment,candidate,x_m,y_m,z_m,normal_x,normal_y,normal_z,rms_m,supervoxel_points\n";
  for (const PlantSegmentation& plant : plants) {
    if (!plant.segmentation) continue;
    const LeafSegmentation& s = *plant.segmentation;
    if (s.cloud && !s.cloud->empty()) {
      const std::string pcd = (folder / ("plant_" + std::to_string(plant.plant_id) + "_segments.pcd")).string();
      if (auto status = writeSegmentCloud(pcd, s); !status) return status;
    }
    for (const LeafSegmentInfo& seg : s.segments) {
      segments << plant.plant_id << ',' << seg.id << ',' << seg.points << ',' << seg.area_m2 << ',' << seg.centroid.x()
               << ',' << seg.centroid.y() << ',' << seg.centroid.z() << '\n';
    }
    for (size_t i = 0; i < s.candidates.size(); ++i) {
      const ProbeTarget& c = s.candidates[i];
      candidates << plant.plant_id << ',' << c.segment << ',' << i << ',' << c.position.x() << ',' << c.position.y()
                 << ',' << c.position.z() << ',' << c.normal.x() << ',' << c.normal.y() << ',' << c.normal.z() << ','
                 << c.rms_m << ',' << c.supervoxel_points << '\n';
    }
  }
  segments.flush();
  candidates.flush();
  if (!segments || !candidates) return Error{dir + ": writing segments.csv or candidates.csv failed"};
  return Status::Ok();
}

}  // namespace leaf_probe
