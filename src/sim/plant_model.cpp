#include "leaf_probe/sim/plant_model.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace leaf_probe {
namespace {

constexpr int kLeafRows = 18;  // along the midrib
constexpr int kLeafCols = 7;   // across the blade
constexpr int kStemSides = 8;
constexpr double kGoldenAngleRad = 2.39996323;  // spiral phyllotaxis of the mock-up and soybean stems
constexpr double kMinEdgeWidthFraction = 0.03;  // keeps the base and tip rows non-degenerate

class Draw {
 public:
  explicit Draw(unsigned seed) : rng_(seed) {}
  explicit Draw(std::seed_seq& seq) : rng_(seq) {}
  double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
  double around(double centre, double spread) { return uniform(centre - spread, centre + spread); }

 private:
  std::mt19937 rng_;
};

// Streams of their own (apart from the species draw) so that growth and new leaves never shift the draws of the
// leaves a plant already has.
enum class Stream : unsigned { kNewLeaf = 1, kGrowth = 2 };

Draw streamDraw(unsigned seed, Stream stream, int index) {
  std::seed_seq seq{seed, static_cast<unsigned>(stream), static_cast<unsigned>(index)};
  return Draw(seq);
}

LabelId addLabel(std::vector<SurfaceLabel>& labels, SurfaceKind kind, int plant, int leaf, const std::string& name) {
  labels.push_back({kind, plant, leaf, name});
  return static_cast<LabelId>(labels.size() - 1);
}

std::string leafName(int plant, int leaf) { return "plant" + std::to_string(plant) + "/leaf" + std::to_string(leaf); }

/// A stem that leans slightly; returns points from the soil upward. The lean curves as it would on a stem of
/// `curve_height_m`, so a stem that grows taller keeps the shape of its lower part.
std::vector<Eigen::Vector3d> stemAxis(double height_m, double lean_rad, double lean_azimuth_rad, int segments,
                                      double curve_height_m) {
  std::vector<Eigen::Vector3d> axis;
  for (int i = 0; i <= segments; ++i) {
    const double s = height_m * i / segments;
    const double offset = std::sin(lean_rad) * s * s / (2.0 * curve_height_m);  // gentle curve, steeper at the top
    axis.emplace_back(offset * std::cos(lean_azimuth_rad), offset * std::sin(lean_azimuth_rad), s);
  }
  return axis;
}

Eigen::Vector3d pointOnAxis(const std::vector<Eigen::Vector3d>& axis, double height_m) {
  const double top = axis.back().z();
  const double u = std::clamp(height_m / top, 0.0, 1.0) * (axis.size() - 1);
  const size_t i = std::min(static_cast<size_t>(u), axis.size() - 2);
  const double f = u - i;
  return (1.0 - f) * axis[i] + f * axis[i + 1];
}

void addStem(PlantMesh& out, std::vector<SurfaceLabel>& labels, int plant, const std::vector<Eigen::Vector3d>& axis,
             double base_radius_m, double top_radius_m) {
  const LabelId stem = addLabel(labels, SurfaceKind::kStem, plant, -1, "plant" + std::to_string(plant) + "/stem");
  std::vector<double> radii;
  for (size_t i = 0; i < axis.size(); ++i) {
    const double f = static_cast<double>(i) / (axis.size() - 1);
    radii.push_back(base_radius_m + f * (top_radius_m - base_radius_m));
  }
  out.mesh.addTube(axis, radii, kStemSides, stem);
}

void addLeaf(PlantMesh& out, std::vector<SurfaceLabel>& labels, int plant, int leaf, const LeafShape& shape,
             const Eigen::Vector3d& origin, double azimuth_rad) {
  out.leaf_count = std::max(out.leaf_count, leaf + 1);
  const LabelId id = addLabel(labels, SurfaceKind::kLeaf, plant, leaf, leafName(plant, leaf));
  out.mesh.addGrid(leafSurface(shape, origin, azimuth_rad, kLeafRows, kLeafCols), kLeafRows, kLeafCols, id);
}

/// The plant's age against its species' reference age, and the leaf nodes along the stem: node i of n sits at
/// height fraction first + span * (i + 0.5) / n of the reference stem. The stem top rises by one node spacing per
/// plastochron (1 at the reference age), and a node emerges when the top passes it; nodes past the n drawn ones
/// are the new leaves of an older plant.
class Growth {
 public:
  Growth(const PlantSpec& spec, double first, double span, int nodes, int max_new_nodes)
      : seed_(spec.seed), first_(first), span_(span), nodes_(nodes), max_new_(max_new_nodes) {
    const double reference = referenceAgeDays(spec.species);
    days_ = spec.age_days ? *spec.age_days - reference : 0.0;
  }
  /// Stem height as a fraction of the reference stem's (never below a stub).
  double stemTopFraction() const {
    constexpr double kMinStemFraction = 0.05;
    return std::max(kMinStemFraction, 1.0 + span_ / nodes_ * days_ / GrowthModel::kPlastochronDays);
  }
  double nodeFraction(int i) const { return first_ + span_ * ((i + 0.5) / nodes_); }
  /// Days since node i emerged, at the reference age and at this age (<= 0: not yet).
  double referenceLeafAgeDays(int i) const {
    return (1.0 - nodeFraction(i)) * nodes_ / span_ * GrowthModel::kPlastochronDays;
  }
  double leafAgeDays(int i) const { return days_ + referenceLeafAgeDays(i); }
  bool emerged(int i) const { return leafAgeDays(i) > 0.0; }
  /// Nodes to build: the drawn ones and the new ones that have emerged.
  int nodeCount() const {
    int n = nodes_;
    while (n < nodes_ + max_new_ && emerged(n)) ++n;
    return n;
  }

  /// Length and width of leaf `i` (the `k`th leaf of its node) scale with this from its drawn shape, and it tilts;
  /// for a drawn leaf the drawn shape is its shape at the reference age, for a new one its final shape.
  void grow(int i, int k, LeafShape& shape) const {
    Draw draw = streamDraw(seed_, Stream::kGrowth, 4 * i + k);
    const double rate = draw.uniform(GrowthModel::kMinDailyGrowth, GrowthModel::kMaxDailyGrowth);
    const double tilt_rad_per_day = draw.around(0.0, GrowthModel::kMaxTiltRateDegPerDay) * kDegToRad;
    const double sway_phase = draw.uniform(-M_PI, M_PI);
    const double growing = std::min(leafAgeDays(i), GrowthModel::kLeafGrowthDays);
    const double reference =
        i < nodes_ ? std::min(referenceLeafAgeDays(i), GrowthModel::kLeafGrowthDays) : GrowthModel::kLeafGrowthDays;
    const double scale = std::pow(1.0 + rate, growing - reference);
    shape.length_m *= scale;
    shape.width_m *= scale;
    const double omega = 2.0 * M_PI / GrowthModel::kSwayPeriodDays;
    const double sway = GrowthModel::kSwayAmplitudeDeg * kDegToRad *
                        (std::sin(omega * days_ + sway_phase) - std::sin(sway_phase));  // 0 at the reference age
    shape.base_elevation_rad += tilt_rad_per_day * (growing - reference) + sway;
  }

 private:
  static constexpr double kDegToRad = M_PI / 180.0;
  unsigned seed_;
  double first_, span_;
  int nodes_, max_new_;
  double days_ = 0.0;
};

void applyVariation(const PlantSpec& spec, LeafShape& shape) {
  shape.length_m *= spec.leaf_length_scale;
  shape.width_m *= spec.leaf_width_scale;
  shape.bend_rad_per_m *= spec.droop_scale;
}

constexpr int kMaxNewArtificialLeaves = 8;
constexpr int kMaxNewSoybeanNodes = 4;
constexpr int kMaxNewMaizeLeaves = 4;

// The paper's artificial plants: ~0.28 m, leaves ~0.13 x 0.03 m in a dense spiral, curled, overlapping.
void buildArtificial(PlantMesh& out, std::vector<SurfaceLabel>& labels, int plant, Draw& draw, double height_m,
                     const PlantSpec& spec) {
  constexpr double kFirst = 0.2, kSpan = 0.78;
  const double stem_height = 0.9 * height_m;
  // The order of these two draws is the one the shipped scenes were drawn with.
  const double lean_azimuth = draw.uniform(-M_PI, M_PI);
  const double lean = draw.uniform(0.0, 0.15);
  const int drawn_leaves = static_cast<int>(draw.uniform(11.0, 15.0));
  const int leaves = spec.leaf_count > 0 ? spec.leaf_count : drawn_leaves;
  const Growth growth(spec, kFirst, kSpan, leaves, kMaxNewArtificialLeaves);
  const auto axis = stemAxis(stem_height * growth.stemTopFraction(), lean, lean_azimuth, 8, stem_height);
  addStem(out, labels, plant, axis, 0.005, 0.003);
  const double azimuth0 = draw.uniform(-M_PI, M_PI);
  const int nodes = growth.nodeCount();
  for (int i = 0; i < nodes; ++i) {
    Draw fresh = streamDraw(spec.seed, Stream::kNewLeaf, i);
    Draw& d = i < leaves ? draw : fresh;
    const double f = (i + 0.5) / leaves;
    LeafShape shape;
    shape.length_m = d.around(0.13, 0.015);
    shape.width_m = d.around(0.03, 0.004);
    shape.base_elevation_rad = d.uniform(0.25, 0.85) + 0.2 * f;  // younger top leaves stand up more
    shape.bend_rad_per_m = d.uniform(2.0, 7.0);
    shape.cup = d.uniform(0.1, 0.35);
    shape.twist_rad = d.around(0.0, 0.5);
    shape.width_exponent = 0.7;
    shape.tip_position = 0.45;
    const double azimuth = azimuth0 + i * kGoldenAngleRad + d.around(0.0, 0.2);
    if (!growth.emerged(i)) continue;  // drawn all the same: the later leaves keep their draws
    const Eigen::Vector3d origin = pointOnAxis(axis, stem_height * growth.nodeFraction(i));
    applyVariation(spec, shape);
    growth.grow(i, 0, shape);
    addLeaf(out, labels, plant, i, shape, origin, azimuth);
  }
}

// Soybean: trifoliate leaves on petioles; broad, nearly flat ovate leaflets.
void buildSoybean(PlantMesh& out, std::vector<SurfaceLabel>& labels, int plant, Draw& draw, double height_m,
                  const PlantSpec& spec) {
  constexpr double kFirst = 0.3, kSpan = 0.7;
  const double stem_height = 0.75 * height_m;
  // The order of these two draws is the one the shipped scenes were drawn with.
  const double lean_azimuth = draw.uniform(-M_PI, M_PI);
  const double lean = draw.uniform(0.0, 0.1);
  const int drawn_nodes = static_cast<int>(draw.uniform(4.0, 6.0));
  const int nodes = spec.leaf_count > 0 ? spec.leaf_count : drawn_nodes;
  const Growth growth(spec, kFirst, kSpan, nodes, kMaxNewSoybeanNodes);
  const auto axis = stemAxis(stem_height * growth.stemTopFraction(), lean, lean_azimuth, 8, stem_height);
  addStem(out, labels, plant, axis, 0.004, 0.0025);
  const LabelId petioles =
      addLabel(labels, SurfaceKind::kStem, plant, -1, "plant" + std::to_string(plant) + "/petioles");
  const double azimuth0 = draw.uniform(-M_PI, M_PI);
  const int grown_nodes = growth.nodeCount();
  for (int i = 0; i < grown_nodes; ++i) {
    Draw fresh = streamDraw(spec.seed, Stream::kNewLeaf, i);
    Draw& d = i < nodes ? draw : fresh;
    const double f = (i + 0.5) / nodes;
    const double azimuth = azimuth0 + i * kGoldenAngleRad + d.around(0.0, 0.2);
    const Eigen::Vector3d node = pointOnAxis(axis, stem_height * growth.nodeFraction(i));
    // The petiole grows with its terminal leaflet.
    LeafShape petiole_growth;
    petiole_growth.length_m = d.uniform(0.05, 0.09) * (1.2 - 0.4 * f);
    const double petiole_elevation = d.uniform(0.5, 0.9);
    LeafShape leaflets[3];
    double sides[3] = {0.0, 0.0, 0.0};
    for (int leaflet = 0; leaflet < 3; ++leaflet) {
      LeafShape& shape = leaflets[leaflet];
      const bool terminal = leaflet == 0;
      shape.length_m = d.around(terminal ? 0.095 : 0.08, 0.01) * (1.1 - 0.3 * f);
      shape.width_m = shape.length_m * d.uniform(0.55, 0.65);
      shape.base_elevation_rad = d.uniform(0.0, 0.25);
      shape.bend_rad_per_m = d.uniform(0.5, 2.5);
      shape.cup = d.uniform(0.0, 0.08);
      shape.twist_rad = d.around(0.0, 0.1);
      shape.width_exponent = 0.5;
      shape.tip_position = 0.4;
      sides[leaflet] = terminal ? 0.0 : (leaflet == 1 ? 1.0 : -1.0) * d.uniform(1.1, 1.4);
    }
    if (!growth.emerged(i)) continue;  // drawn all the same: the later nodes keep their draws
    growth.grow(i, 3, petiole_growth);
    const double petiole_length = petiole_growth.length_m;
    const Eigen::Vector3d heading(std::cos(azimuth), std::sin(azimuth), 0.0);
    std::vector<Eigen::Vector3d> petiole;
    constexpr int kPetioleSegments = 4;
    for (int k = 0; k <= kPetioleSegments; ++k) {
      const double s = petiole_length * k / kPetioleSegments;
      const double e = petiole_elevation - 3.0 * s;  // petioles arch outward
      petiole.push_back(node + s * (std::cos(e) * heading + std::sin(e) * Eigen::Vector3d::UnitZ()));
    }
    out.mesh.addTube(petiole, std::vector<double>(petiole.size(), 0.0015), kStemSides, petioles);
    const Eigen::Vector3d tip = petiole.back();
    for (int leaflet = 0; leaflet < 3; ++leaflet) {
      LeafShape shape = leaflets[leaflet];
      applyVariation(spec, shape);
      growth.grow(i, leaflet, shape);
      addLeaf(out, labels, plant, 3 * i + leaflet, shape, tip, azimuth + sides[leaflet]);
    }
  }
}

// Maize: a straight thick stem with two ranks of long strap leaves that arch, cup and twist.
void buildMaize(PlantMesh& out, std::vector<SurfaceLabel>& labels, int plant, Draw& draw, double height_m,
                const PlantSpec& spec) {
  constexpr double kFirst = 0.15, kSpan = 0.85;
  const double stem_height = 0.8 * height_m;
  // The order of these two draws is the one the shipped scenes were drawn with.
  const double lean_azimuth = draw.uniform(-M_PI, M_PI);
  const double lean = draw.uniform(0.0, 0.05);
  const int drawn_leaves = static_cast<int>(draw.uniform(6.0, 8.0));
  const int leaves = spec.leaf_count > 0 ? spec.leaf_count : drawn_leaves;
  const Growth growth(spec, kFirst, kSpan, leaves, kMaxNewMaizeLeaves);
  const auto axis = stemAxis(stem_height * growth.stemTopFraction(), lean, lean_azimuth, 8, stem_height);
  addStem(out, labels, plant, axis, 0.009, 0.005);
  const double azimuth0 = draw.uniform(-M_PI, M_PI);
  const int nodes = growth.nodeCount();
  for (int i = 0; i < nodes; ++i) {
    Draw fresh = streamDraw(spec.seed, Stream::kNewLeaf, i);
    Draw& d = i < leaves ? draw : fresh;
    const double f = (i + 0.5) / leaves;
    LeafShape shape;
    shape.length_m = d.around(0.36, 0.05) * (1.1 - 0.35 * f);
    shape.width_m = d.around(0.045, 0.008);
    shape.base_elevation_rad = d.uniform(0.9, 1.25);
    shape.bend_rad_per_m = d.uniform(4.5, 7.5);
    shape.cup = d.uniform(0.25, 0.5);
    shape.twist_rad = d.around(0.0, 1.0) + (i % 2 ? 1.2 : -1.2);
    shape.width_exponent = 0.25;
    shape.tip_position = 0.3;
    const double azimuth = azimuth0 + i * M_PI + d.around(0.0, 0.35);
    if (!growth.emerged(i)) continue;  // drawn all the same: the later leaves keep their draws
    const Eigen::Vector3d origin = pointOnAxis(axis, stem_height * growth.nodeFraction(i));
    applyVariation(spec, shape);
    growth.grow(i, 0, shape);
    addLeaf(out, labels, plant, i, shape, origin, azimuth);
  }
}

}  // namespace

double referenceAgeDays(const std::string& species) {
  // About the age of a potted plant of that size in a growth chamber; the drawn shapes stand for it.
  if (species == "soybean") return 28.0;
  if (species == "maize") return 35.0;
  return 21.0;
}

const std::vector<std::string>& knownSpecies() {
  static const std::vector<std::string> kSpecies = {"artificial", "soybean", "maize"};
  return kSpecies;
}

std::vector<Eigen::Vector3f> leafSurface(const LeafShape& shape, const Eigen::Vector3d& origin, double azimuth_rad,
                                         int rows, int cols) {
  std::vector<Eigen::Vector3f> grid;
  grid.reserve(static_cast<size_t>(rows) * cols);
  const Eigen::Vector3d heading(std::cos(azimuth_rad), std::sin(azimuth_rad), 0.0);
  const Eigen::Vector3d side0(-std::sin(azimuth_rad), std::cos(azimuth_rad), 0.0);
  const double ds = shape.length_m / (rows - 1);
  Eigen::Vector3d midrib = origin;
  // The widest point sits at tip_position: remap u so that sin(pi * w(u)) peaks there.
  const double skew = std::log(0.5) / std::log(std::clamp(shape.tip_position, 0.05, 0.95));
  for (int r = 0; r < rows; ++r) {
    const double u = static_cast<double>(r) / (rows - 1);
    const double s = u * shape.length_m;
    const double elevation = shape.base_elevation_rad - shape.bend_rad_per_m * s;
    const Eigen::Vector3d tangent = std::cos(elevation) * heading + std::sin(elevation) * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d side = Eigen::AngleAxisd(shape.twist_rad * u, tangent) * side0;
    const Eigen::Vector3d up = tangent.cross(side);  // blade normal (upper side)
    const double width = shape.width_m * std::max(std::pow(std::sin(M_PI * std::pow(u, skew)), shape.width_exponent),
                                                  kMinEdgeWidthFraction);
    for (int c = 0; c < cols; ++c) {
      const double t = 1.0 - 2.0 * c / (cols - 1);  // +1 .. -1 across the blade: triangle normals point up
      const double half = 0.5 * width;
      grid.push_back((midrib + side * (t * half) + up * (shape.cup * t * t * half)).cast<float>());
    }
    midrib += tangent * ds;
  }
  return grid;
}

Result<PlantMesh> generatePlant(const PlantSpec& spec, int plant_index, const Isometry& T_base_plant,
                                std::vector<SurfaceLabel>& labels) {
  struct Species {
    const char* name;
    double default_height_m;
    void (*build)(PlantMesh&, std::vector<SurfaceLabel>&, int, Draw&, double, const PlantSpec&);
  };
  static const Species kModels[] = {
      {"artificial", 0.28, buildArtificial}, {"soybean", 0.30, buildSoybean}, {"maize", 0.45, buildMaize}};
  for (const auto& model : kModels) {
    if (spec.species != model.name) continue;
    const double height = spec.height_m > 0.0 ? spec.height_m : model.default_height_m;
    if (!std::isfinite(height) || height > 2.0)
      return Error{"plant height " + std::to_string(height) + " m is invalid"};
    constexpr double kMaxAgeDays = 365.0;
    if (spec.age_days && !(*spec.age_days >= 0.0 && *spec.age_days <= kMaxAgeDays))
      return Error{"plant age " + std::to_string(*spec.age_days) + " days is outside [0, 365]"};
    constexpr double kMaxScale = 5.0;
    for (double scale : {spec.leaf_length_scale, spec.leaf_width_scale}) {
      if (!(scale > 0.0 && scale <= kMaxScale))
        return Error{"leaf scale " + std::to_string(scale) + " is outside (0, 5]"};
    }
    if (!(spec.droop_scale >= 0.0 && spec.droop_scale <= kMaxScale))
      return Error{"droop_scale " + std::to_string(spec.droop_scale) + " is outside [0, 5]"};
    constexpr int kMaxLeafNodes = 40;
    if (spec.leaf_count < 0 || spec.leaf_count > kMaxLeafNodes)
      return Error{"leaf_count " + std::to_string(spec.leaf_count) + " is outside [0, 40]"};
    PlantMesh out;
    Draw draw(spec.seed);
    model.build(out, labels, plant_index, draw, height, spec);
    const Eigen::Isometry3f T = T_base_plant.cast<float>();
    for (auto& v : out.mesh.vertices) v = T * v;
    return out;
  }
  std::string list;
  for (const auto& s : knownSpecies()) list += (list.empty() ? "" : ", ") + s;
  return Error{"unknown species '" + spec.species + "' (known: " + list + ")"};
}

}  // namespace leaf_probe
