// Labelled triangle meshes of the simulated chamber: every triangle carries the id of the surface it belongs to
// (a wall, a pot, a stem, one leaf), so ray hits and ground truth can be traced back to a plant and a leaf.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "leaf_probe/common/types.h"

namespace leaf_probe {

enum class SurfaceKind : uint8_t { kFloor, kWall, kMobileBase, kPot, kSoil, kStem, kLeaf, kBlock };

const char* toString(SurfaceKind kind);

/// What a label id stands for. plant and leaf are -1 where they do not apply (walls, pots have plant only).
struct SurfaceLabel {
  SurfaceKind kind = SurfaceKind::kWall;
  int plant = -1;
  int leaf = -1;
  std::string name;  // e.g. "plant2/leaf5", "wall_back"
};

using LabelId = uint32_t;

struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> triangles;  // counter-clockwise seen from the side the normal points to
  std::vector<LabelId> triangle_labels;    // one per triangle

  size_t size() const { return triangles.size(); }
  void append(const TriangleMesh& other);
  /// Unit geometric normal of triangle i (zero for a degenerate triangle).
  Eigen::Vector3f normal(size_t i) const;
  /// Axis-aligned box with outward normals.
  void addBox(const Eigen::Vector3d& min, const Eigen::Vector3d& max, LabelId label);
  /// Box of `size_m` (along its own axes) centred at the origin of `T_base_box`, outward normals.
  void addBox(const Isometry& T_base_box, const Eigen::Vector3d& size_m, LabelId label);
  /// Regular grid of (rows x cols) vertices, row-major, becomes 2*(rows-1)*(cols-1) triangles.
  void addGrid(const std::vector<Eigen::Vector3f>& grid, int rows, int cols, LabelId label);
  /// Generalised cylinder around a polyline (tube) with `sides` facets, radii per polyline point.
  void addTube(const std::vector<Eigen::Vector3d>& axis, const std::vector<double>& radii, int sides, LabelId label);
  /// Flat disk (triangle fan) at `centre`, normal +z, radius r.
  void addDisk(const Eigen::Vector3d& centre, double radius_m, int sides, LabelId label);
};

}  // namespace leaf_probe
