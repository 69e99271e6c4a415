// Plant separation by what joins to what (issue 24 item 1, docs/perception.md "Plant separation"): find the pots
// (RANSAC circles in a slab just above the floor, plus pot positions known from earlier jobs), find each pot's
// stem(s) just above its rim, and give every cropped point to the plant whose stem it reaches along the cloud: a
// multi-source Dijkstra over a voxel neighbour graph, whose edges cost their length plus a penalty for stepping off
// the local surface (where two leaves lie on each other). Points no stem reaches within max_geodesic_m are
// unassigned (-1), never guessed. The paper's k-means (plant_clustering.h) stays selectable.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "leaf_probe/common/result.h"
#include "leaf_probe/perception/plant_clustering.h"

namespace leaf_probe {

enum class PlantSeparationMethod {
  kConnectivity,  ///< pots, stems, geodesic assignment along the cloud
  kKmeans,        ///< the paper's k-means++ on the top view, one cell per plant (clusterPlants)
};

/// "connectivity" / "kmeans"; anything else is an error naming the valid values.
Result<PlantSeparationMethod> plantSeparationMethodFromString(const std::string& text);
std::string toString(PlantSeparationMethod method);

struct ConnectivitySeparationConfig {
  // Pots: RANSAC circles in horizontal slabs from the crop box's bottom (the floor) up: a pot's wall near the floor,
  // its rim and the soil disc inside it (what a camera from above sees) each give its circle; circles of one pot in
  // several slabs are one pot (its lowest).
  double pot_slab_height_m = 0.04;
  double pot_slab_step_m = 0.02;
  double pot_search_height_m = 0.25;  ///< slabs up to this far above the crop box's bottom (the tallest pot)
  double min_pot_radius_m = 0.05;     ///< RANSAC circle radius limits
  double max_pot_radius_m = 0.20;
  double pot_fit_tolerance_m = 0.006;  ///< a point within this of the circle is an inlier
  int min_pot_points = 40;             ///< inliers for a circle to be a pot
  double min_pot_arc_deg = 150.0;      ///< the inliers must cover this much of the circle (a camera sees one side)
  double pot_cluster_gap_m = 0.01;     ///< slab points closer than this are one group (a pot, or touching pots)
  double pot_overlap_m = 0.02;         ///< two circles overlapping by more than this are one pot (pots are solid)
  int pot_ransac_iterations = 500;
  // Rim and stems.
  double rim_ring_width_m = 0.015;    ///< points within this of the pot circle (top view) are its wall and rim
  double rim_density_fraction = 0.2;  ///< a height band is wall where the ring holds this share of its densest band
  double rim_gap_m = 0.02;            ///< the wall ends below the first band this tall without wall
  /// Points inside the pot (within its radius + rim_ring_width_m, up to its rim + this) are the pot's: its plant's
  /// without a path, and never a bridge between plants.
  double pot_top_margin_m = 0.01;
  double stem_band_height_m = 0.04;          ///< stems are looked for in this band above the rim
  double stem_search_radius_fraction = 0.6;  ///< ... within this fraction of the pot radius from its axis
  double stem_cluster_gap_m = 0.008;         ///< band points closer than this are one stem
  /// A stem is at most this wide (top view) at the band's bottom; a pot with no stem seen (a camera from above
  /// rarely sees it) grows from the band cluster nearest its axis.
  double max_stem_width_m = 0.04;
  double min_stem_height_fraction = 0.6;  ///< a stem's cluster stands through this share of the band ...
  double stem_base_slice_m = 0.015;       ///< ... and is at most max_stem_width_m wide in this slice at its bottom,
  double max_stem_tilt_deg = 30.0;        ///< ... and upright there (a leaf rising through the slice is not)
  /// No stem in the band: the band moves up to the lowest point near the axis, up to this far above the rim.
  double base_search_height_m = 0.10;
  int min_stem_points = 4;  ///< fewer band points than this are noise
  // The graph.
  double graph_voxel_m = 0.005;     ///< the cloud is thinned to this voxel grid before the graph is built
  int graph_neighbours = 12;        ///< edges to the nearest voxels ...
  double max_edge_m = 0.015;        ///< ... no longer than this: a gap wider than this separates
  int normal_neighbours = 20;       ///< voxels in the local plane fit (surface normal)
  double off_surface_weight = 4.0;  ///< an edge costs length + this x its mean component along the two normals
  double turn_weight = 12.0;        ///< ... + this x length x (1 - cos) of its turn from the path's direction
  double turn_window_m = 0.02;      ///< the path's direction: over this much of it
  double max_geodesic_m = 1.5;      ///< points further than this from every stem along the cloud are unassigned
};

/// A pot given from outside (a study keeps pot positions between jobs): its centre in the top view (base_link).
struct PotPrior {
  Eigen::Vector2d centre_m = Eigen::Vector2d::Zero();
  double radius_m = 0.14;
};

struct PotInfo {
  Eigen::Vector2d centre_m = Eigen::Vector2d::Zero();
  double radius_m = 0.0;
  double rim_z_m = 0.0;
  int inliers = 0;  ///< RANSAC inliers (0: a prior no circle confirmed)
  bool from_prior = false;
  /// Where the plant grows from: the centroids of the narrow (stem) clusters above the rim, or of the band cluster
  /// nearest the axis when no stem is seen (stem_seen false); empty: nothing above the rim (an empty pot).
  std::vector<Eigen::Vector3d> stems_m;
  bool stem_seen = false;
  int plant = -1;  ///< its plant's id (PlantBox::id), -1 = no stem (an empty pot)
};

struct PlantSeparationRequest {
  /// The user's count (--plants): 0 = not given. Connectivity reports a disagreement with the pots found (a warning;
  /// the pots win); k-means needs it, and connectivity falls back to k-means with it when no pot is found.
  int num_plants = 0;
  std::vector<PotPrior> prior_pots;
};

struct PlantSeparation {
  PlantSeparationMethod method = PlantSeparationMethod::kConnectivity;  ///< the method that produced the result
  std::vector<PlantBox> plants;  ///< visit order (by y, then x); boxes over each plant's own points
  std::vector<PotInfo> pots;     ///< connectivity only
  /// One entry per input point: its plant's id, or -1 (outside the crop box, non-finite, or reached by no stem).
  std::vector<int> labels;
  int unassigned_points = 0;          ///< cropped, finite points with label -1
  std::vector<std::string> warnings;  ///< count disagreements, pots with two stems, empty pots, fallbacks
};

/// config/job.yaml `job.plant_separation.method` and `job.plant_separation.connectivity`; the crop box, the box
/// quantile and the k-means settings are the PlantClusteringConfig beside it (both methods crop and box alike).
struct PlantSeparationConfig {
  PlantSeparationMethod method = PlantSeparationMethod::kKmeans;
  ConnectivitySeparationConfig connectivity;
};

/// Separates the chamber cloud by separation.method. Errors: k-means without a count; connectivity with no pot found
/// and no count to fall back on (with a count: k-means, and a warning); too few points; what clusterPlants refuses.
Result<PlantSeparation> separatePlants(const std::vector<Eigen::Vector3f>& cloud_base,
                                       const PlantSeparationRequest& request, const PlantClusteringConfig& common,
                                       const PlantSeparationConfig& separation);

/// The pots alone (exposed for tests and tools): circles in the floor slab merged with the priors, each with its rim
/// height and the stems above it.
std::vector<PotInfo> findPots(const std::vector<Eigen::Vector3f>& cropped_base, double slab_bottom_m,
                              const std::vector<PotPrior>& priors, const ConnectivitySeparationConfig& config);

}  // namespace leaf_probe
