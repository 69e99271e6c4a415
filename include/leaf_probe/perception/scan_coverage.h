// What the profilometer sweeps of a plant observed, and what they did not: lost lines (a busy PC, a driver that
// cannot keep up) and passes that could not be swept leave space that nobody looked at. Unobserved is not free:
//  - fusion replaces a Kinect point by the scan only where a placed line covered it (fuseScansIntoMap);
//  - the unobserved volume inside the plant's region becomes obstacle points (unobservedPoints), so the planner's
//    occupancy and the exact validator keep the arm out of it, as OctoMap's "unknown" near plants would.
// Geometry of a pass: the scanner moves along `direction` from `start_m`; its line runs along `across`; a line
// observes the band |across offset| <= half_width_m below it. Coverage along the pass is kept as intervals of
// s = (scanner origin - start_m) . direction.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <unordered_set>
#include <utility>
#include <vector>

#include "leaf_probe/perception/chamber_mapper.h"
#include "leaf_probe/perception/sweep_assembler.h"

namespace leaf_probe {

struct ScanCoverageConfig {
  /// Spacing of the obstacle points that fill unobserved space. A robot box (half extents + the job's clearance)
  /// whose inscribed sphere has a radius over lattice_m * sqrt(3) / 2 (6.9 mm at 8 mm) always contains one.
  double lattice_m = 0.008;
  /// Unobserved space reaches this far above the highest map point (Kinect) over it: the Kinect saw free space
  /// above the canopy, within its noise (~1 cm at 1.3 m).
  double top_margin_m = 0.02;
  /// Uncovered stretches of a pass shorter than this are not gaps: the surfaces seen on both sides bound whatever
  /// crosses them, and no robot box (the probe stick is the thinnest, ~1 cm) fits into one.
  double min_gap_m = 0.005;
  /// Space behind a scanned surface, along the line's ray, up to this far, that no other ray passed through is
  /// unknown and filled like unobserved space (ObservedSpace); 0 turns it off (the paper: unseen is free).
  double shadow_depth_m = 0.30;
};

/// One pass of a plant's sweeps, as planned, and where its lines were placed (all of its sweeps together).
struct SweepStrip {
  Eigen::Vector3d start_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();
  Eigen::Vector3d across = Eigen::Vector3d::UnitY();
  double length_m = 0.0;
  double half_width_m = 0.0;
  std::vector<std::pair<double, double>> covered_s;  ///< merged, sorted intervals of s

  /// Adds a sweep's placed lines (scanner origins) to the covered intervals, each widened by pad_m.
  void addCovered(const std::vector<CoveredStretch>& stretches, double pad_m);
  /// [0, length_m] minus the covered intervals: stretches of at least min_gap_m.
  std::vector<std::pair<double, double>> uncovered(double min_gap_m) const;
  double uncoveredLength(double min_gap_m) const;
  /// A point below the strip that a placed line of it passed over.
  bool observed(const Eigen::Vector3d& p_m) const;
};

/// Axis-aligned region (base_link) that unobserved space is confined to: the plant and the sweeps' margins.
struct CoverageRegion {
  Eigen::Vector3d min_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d max_m = Eigen::Vector3d::Zero();
};

/// The sweeps of one plant.
struct PlantCoverage {
  std::vector<SweepStrip> strips;
  CoverageRegion region;

  bool observed(const Eigen::Vector3d& p_m) const;
  /// Lattice points (a grid of spacing lattice_m fixed in base_link) inside the region that lie under an uncovered
  /// stretch of some strip and that no strip observed, up to top_margin_m above the highest of `map_points` over
  /// the stretch (the region's top + top_margin_m where the map has none).
  std::vector<Eigen::Vector3d> unobservedPoints(const std::vector<Eigen::Vector3d>& map_points,
                                                const ScanCoverageConfig& config) const;
};

/// Which space the profilometer's rays observed, on a grid of `cell_m`: a cell a ray passed through before its hit is
/// free; a cell behind a hit (along the ray, up to max_depth_m beyond it) is in that surface's shadow. A cell in some
/// shadow that no ray passed through is unknown, and unknown is not free: under a top leaf, where a lower leaf may
/// reach that neither the lines nor the Kinect saw (maize_twisted: a final approach under the top leaf touched one).
class ObservedSpace {
 public:
  ObservedSpace(double cell_m, double max_depth_m) : cell_m_(cell_m), max_depth_m_(max_depth_m) {}
  /// One ray of a line, from the scanner origin to the point it measured.
  void addRay(const Eigen::Vector3d& origin_m, const Eigen::Vector3d& hit_m);
  /// Cell centres inside `region` in some shadow that no ray passed through and no ray ended in (the surfaces
  /// themselves are their own points), nor the Kinect saw free when it is given: its oblique views see under leaves.
  /// `seen_by_kinect` counts the cells left out for that.
  std::vector<Eigen::Vector3d> unknownPoints(const CoverageRegion& region, const KinectSpace* kinect = nullptr,
                                             size_t* seen_by_kinect = nullptr) const;
  double cellSize() const { return cell_m_; }

 private:
  using Key = int64_t;
  Key keyOf(const Eigen::Vector3d& p) const;
  Eigen::Vector3d centreOf(Key key) const;
  double cell_m_;
  double max_depth_m_;
  std::unordered_set<Key> free_, hit_, shadow_;
};

/// The scans replace the map (Kinect) points they explain: a map point is dropped when a placed line of its plant
/// observed it and a scanned point lies within radius_m of it; everything else stays (what the profilometer did not
/// see: stems under the canopy, undersides, shadows, lost lines). Returns the kept map points, then every scan point.
std::vector<Eigen::Vector3d> fuseScansIntoMap(const std::vector<Eigen::Vector3d>& map_points,
                                              const std::vector<std::vector<Eigen::Vector3f>>& scans,
                                              const std::vector<PlantCoverage>& coverage, double radius_m);

}  // namespace leaf_probe
