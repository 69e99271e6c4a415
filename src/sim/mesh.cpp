#include "leaf_probe/sim/mesh.h"

#include <cmath>

namespace leaf_probe {

const char* toString(SurfaceKind kind) {
  switch (kind) {
    case SurfaceKind::kFloor:
      return "floor";
    case SurfaceKind::kWall:
      return "wall";
    case SurfaceKind::kMobileBase:
      return "mobile_base";
    case SurfaceKind::kPot:
      return "pot";
    case SurfaceKind::kSoil:
      return "soil";
    case SurfaceKind::kStem:
      return "stem";
    case SurfaceKind::kLeaf:
      return "leaf";
    case SurfaceKind::kBlock:
      return "block";
  }
  return "unknown";
}

void TriangleMesh::append(const TriangleMesh& other) {
  const int offset = static_cast<int>(vertices.size());
  vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
  for (const auto& t : other.triangles) triangles.push_back(t + Eigen::Vector3i::Constant(offset));
  triangle_labels.insert(triangle_labels.end(), other.triangle_labels.begin(), other.triangle_labels.end());
}

Eigen::Vector3f TriangleMesh::normal(size_t i) const {
  const Eigen::Vector3i& t = triangles[i];
  const Eigen::Vector3f n = (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]);
  const float len = n.norm();
  return len > 0.0f ? Eigen::Vector3f(n / len) : Eigen::Vector3f::Zero();
}

void TriangleMesh::addBox(const Eigen::Vector3d& min, const Eigen::Vector3d& max, LabelId label) {
  const int base = static_cast<int>(vertices.size());
  for (int i = 0; i < 8; ++i) {
    vertices.emplace_back(static_cast<float>((i & 1) ? max.x() : min.x()),
                          static_cast<float>((i & 2) ? max.y() : min.y()),
                          static_cast<float>((i & 4) ? max.z() : min.z()));
  }
  // Two triangles per face, vertex bits (x=1, y=2, z=4), ordered for outward normals.
  static const int kFaces[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                                    {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  for (const auto& f : kFaces) {
    triangles.emplace_back(base + f[0], base + f[1], base + f[2]);
    triangle_labels.push_back(label);
  }
}

void TriangleMesh::addBox(const Isometry& T_base_box, const Eigen::Vector3d& size_m, LabelId label) {
  const size_t first = vertices.size();
  addBox(-0.5 * size_m, 0.5 * size_m, label);
  for (size_t i = first; i < vertices.size(); ++i)
    vertices[i] = (T_base_box * vertices[i].cast<double>()).cast<float>();
}

void TriangleMesh::addGrid(const std::vector<Eigen::Vector3f>& grid, int rows, int cols, LabelId label) {
  const int base = static_cast<int>(vertices.size());
  vertices.insert(vertices.end(), grid.begin(), grid.end());
  for (int r = 0; r + 1 < rows; ++r) {
    for (int c = 0; c + 1 < cols; ++c) {
      const int a = base + r * cols + c;
      const int b = a + 1;
      const int d = a + cols;
      const int e = d + 1;
      triangles.emplace_back(a, b, e);
      triangles.emplace_back(a, e, d);
      triangle_labels.push_back(label);
      triangle_labels.push_back(label);
    }
  }
}

void TriangleMesh::addTube(const std::vector<Eigen::Vector3d>& axis, const std::vector<double>& radii, int sides,
                           LabelId label) {
  if (axis.size() < 2 || radii.size() != axis.size() || sides < 3) return;
  std::vector<Eigen::Vector3f> grid;
  Eigen::Vector3d reference = Eigen::Vector3d::UnitX();
  for (size_t i = 0; i < axis.size(); ++i) {
    const Eigen::Vector3d tangent = (axis[std::min(i + 1, axis.size() - 1)] - axis[i == 0 ? 0 : i - 1]).normalized();
    if (std::abs(tangent.dot(reference)) > 0.9) reference = Eigen::Vector3d::UnitY();
    const Eigen::Vector3d u = tangent.cross(reference).normalized();
    const Eigen::Vector3d v = tangent.cross(u);
    for (int s = 0; s <= sides; ++s) {
      const double phi = 2.0 * M_PI * s / sides;
      grid.push_back((axis[i] + radii[i] * (std::cos(phi) * u + std::sin(phi) * v)).cast<float>());
    }
  }
  addGrid(grid, static_cast<int>(axis.size()), sides + 1, label);
}

void TriangleMesh::addDisk(const Eigen::Vector3d& centre, double radius_m, int sides, LabelId label) {
  const int base = static_cast<int>(vertices.size());
  vertices.push_back(centre.cast<float>());
  for (int s = 0; s < sides; ++s) {
    const double phi = 2.0 * M_PI * s / sides;
    vertices.push_back((centre + radius_m * Eigen::Vector3d(std::cos(phi), std::sin(phi), 0.0)).cast<float>());
  }
  for (int s = 0; s < sides; ++s) {
    triangles.emplace_back(base, base + 1 + s, base + 1 + (s + 1) % sides);
    triangle_labels.push_back(label);
  }
}

}  // namespace leaf_probe
