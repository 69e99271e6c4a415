#include "leaf_probe/probing/job_markers.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

namespace leaf_probe {

namespace {

constexpr double kGoldenRatioConjugate = 0.61803398875;
constexpr double kRedBelow = 0.06;  // hues kept clear of red (rejected points)
constexpr double kRedAbove = 0.9;
constexpr double kValues[] = {1.0, 0.78, 0.9};
constexpr double kSaturations[] = {0.85, 0.65, 1.0};

Rgba hsv(double h, double s, double v) {
  // As matplotlib.colors.hsv_to_rgb.
  const int i = static_cast<int>(h * 6.0) % 6;
  const double f = h * 6.0 - std::floor(h * 6.0);
  const double p = v * (1.0 - s), q = v * (1.0 - s * f), t = v * (1.0 - s * (1.0 - f));
  const double rgb[6][3] = {{v, t, p}, {q, v, p}, {p, v, t}, {p, q, v}, {t, p, v}, {v, p, q}};
  return {static_cast<float>(rgb[i][0]), static_cast<float>(rgb[i][1]), static_cast<float>(rgb[i][2]), 1.0f};
}

Rgba hex(unsigned rgb) {
  return {((rgb >> 16) & 0xff) / 255.0f, ((rgb >> 8) & 0xff) / 255.0f, (rgb & 0xff) / 255.0f, 1.0f};
}

std::vector<Rgba> distinctColours(int n) {
  std::vector<Rgba> out;
  double hue = 0.12;
  for (int i = 1; static_cast<int>(out.size()) < n; ++i) {
    hue = std::fmod(hue + kGoldenRatioConjugate, 1.0);
    if (hue < kRedBelow || hue > kRedAbove) continue;
    out.push_back(hsv(hue, kSaturations[(i / 3) % 3], kValues[i % 3]));
  }
  return out;
}

}  // namespace

Rgba distinctColour(int index) { return distinctColours(std::max(0, index) + 1).back(); }

Rgba rejectedColour() { return hex(0xe41a1c); }

Rgba outcomeColour(ProbeOutcome outcome) {
  switch (outcome) {
    case ProbeOutcome::kProbed:
      return hex(0x2ca02c);
    case ProbeOutcome::kSkipped:
      return hex(0xb0b0b0);
    case ProbeOutcome::kUnreachable:
      return hex(0xff7f0e);
    case ProbeOutcome::kNoPath:
      return hex(0x9467bd);
    case ProbeOutcome::kExecutionFailed:
      return hex(0x000000);
    case ProbeOutcome::kInstrumentFailed:
      return hex(0x8c564b);
  }
  return hex(0xb0b0b0);
}

namespace {

using MarkerType = MarkerData::Type;

// A box per plant and its name above it.
void appendPlantBoxes(const std::vector<PlantBox>& boxes, const JobMarkerConfig& config, std::vector<MarkerData>& out) {
  for (size_t i = 0; i < boxes.size(); ++i) {
    const PlantBox& b = boxes[i];
    MarkerData box;
    box.ns = job_markers::kPlantBoxes;
    box.id = b.id;
    box.type = MarkerType::kCube;
    box.position = (b.min_m + b.max_m) / 2.0;
    box.scale = (b.max_m - b.min_m).cwiseMax(Eigen::Vector3d::Constant(1e-3));
    box.colour = distinctColour(b.id);  // as kinect_mapper's plant boxes
    box.colour.a = static_cast<float>(config.box_alpha);
    out.push_back(box);
    MarkerData label;
    label.ns = job_markers::kPlantLabels;
    label.id = b.id;
    label.type = MarkerType::kText;
    label.position = Eigen::Vector3d(box.position.x(), box.position.y(), b.max_m.z() + 0.04);
    label.scale = Eigen::Vector3d::Constant(0.04);  // text height in z
    label.text = "plant " + std::to_string(b.id);
    out.push_back(label);
  }
}

// Colour by rank of the segment id, as the report's Figure 10 does.
std::map<int, Rgba> segmentColours(const std::vector<int>& labels) {
  std::set<int> ids;
  for (int l : labels) {
    if (l >= 0) ids.insert(l);
  }
  const std::vector<Rgba> palette = distinctColours(static_cast<int>(ids.size()));
  std::map<int, Rgba> colour_of;
  int rank = 0;
  for (int id : ids) colour_of[id] = palette[rank++];
  return colour_of;
}

// The plant's points, thinned to at most max_points_per_plant, each in its segment's colour.
MarkerData segmentPoints(int plant_id, const std::vector<Eigen::Vector3f>& points, const std::vector<int>& labels,
                         std::map<int, Rgba>& colour_of, const JobMarkerConfig& config) {
  MarkerData marker;
  marker.ns = job_markers::kSegments;
  marker.id = plant_id;
  marker.type = MarkerType::kPoints;
  marker.scale = Eigen::Vector3d::Constant(config.point_size_m);
  const size_t limit = std::max<size_t>(1, config.max_points_per_plant);
  const size_t stride = (points.size() + limit - 1) / limit;
  for (size_t i = 0; i < points.size(); i += stride) {
    marker.points.push_back(points[i].cast<double>());
    marker.colours.push_back(labels[i] >= 0 ? colour_of[labels[i]] : rejectedColour());
  }
  return marker;
}

// Each segment's id (as in the results files) above its points, in its colour.
void appendSegmentLabels(int plant_id, const std::vector<Eigen::Vector3f>& points, const std::vector<int>& labels,
                         std::map<int, Rgba>& colour_of, std::vector<MarkerData>& out) {
  std::map<int, std::pair<Eigen::Vector3d, size_t>> sum_of;
  std::map<int, double> top_of;
  for (size_t i = 0; i < points.size(); ++i) {
    const int l = labels[i];
    if (l < 0) continue;
    auto& [sum, n] = sum_of[l];
    if (n == 0) sum.setZero();
    sum += points[i].cast<double>();
    ++n;
    auto top = top_of.find(l);
    if (top == top_of.end() || points[i].z() > top->second) top_of[l] = points[i].z();
  }
  for (const auto& [id, s] : sum_of) {
    MarkerData label;
    label.ns = job_markers::kSegmentLabels;
    label.id = plant_id * 1000 + id;
    label.type = MarkerType::kText;
    const Eigen::Vector3d centre = s.first / static_cast<double>(s.second);
    label.position = Eigen::Vector3d(centre.x(), centre.y(), top_of[id] + 0.015);
    label.scale = Eigen::Vector3d::Constant(0.02);  // text height in z
    label.colour = colour_of[id];
    label.text = "seg " + std::to_string(id);
    out.push_back(std::move(label));
  }
}

// A plant's segmented points and its segments' names; labels must be one per point.
void appendSegments(int plant_id, const std::vector<Eigen::Vector3f>& points, const std::vector<int>& labels,
                    const JobMarkerConfig& config, std::vector<MarkerData>& out) {
  std::map<int, Rgba> colour_of = segmentColours(labels);
  out.push_back(segmentPoints(plant_id, points, labels, colour_of, config));
  appendSegmentLabels(plant_id, points, labels, colour_of, out);
}

// A plant's candidate targets as spheres, and their normals as short lines.
void appendCandidates(int plant_id, const std::vector<ProbeTarget>& candidates, const JobMarkerConfig& config,
                      std::vector<MarkerData>& out) {
  MarkerData spheres;
  spheres.ns = job_markers::kCandidates;
  spheres.id = plant_id;
  spheres.type = MarkerType::kSphereList;
  spheres.scale = Eigen::Vector3d::Constant(config.candidate_size_m);
  MarkerData normals;
  normals.ns = job_markers::kCandidateNormals;
  normals.id = plant_id;
  normals.type = MarkerType::kLineList;
  normals.scale = Eigen::Vector3d::Constant(config.line_width_m / 2.0);
  for (const ProbeTarget& c : candidates) {
    spheres.points.push_back(c.position);
    normals.points.push_back(c.position);
    normals.points.push_back(c.position + config.normal_length_m * c.normal.normalized());
  }
  out.push_back(std::move(spheres));
  out.push_back(std::move(normals));
}

// The attempts' markers, gathered over all attempts: a sphere list per outcome, the probe poses and the approaches.
struct AttemptMarkers {
  std::map<ProbeOutcome, MarkerData> outcomes;
  MarkerData poses;
  MarkerData approaches;

  explicit AttemptMarkers(const JobMarkerConfig& config) {
    poses.ns = job_markers::kProbePoses;
    poses.type = MarkerType::kLineList;
    poses.scale = Eigen::Vector3d::Constant(config.line_width_m);
    approaches.ns = job_markers::kApproaches;
    approaches.type = MarkerType::kLineList;
    approaches.scale = Eigen::Vector3d::Constant(config.line_width_m);
  }

  void add(const ProbeAttempt& row, const std::optional<Eigen::Vector3d>& approach_tip, const UrKinematics& kinematics,
           const JobMarkerConfig& config) {
    auto it = outcomes.find(row.outcome);
    if (it == outcomes.end()) {
      MarkerData m;
      m.ns = job_markers::kOutcomes;
      m.id = static_cast<int>(row.outcome);
      m.type = MarkerType::kSphereList;
      m.scale = Eigen::Vector3d::Constant(config.outcome_size_m);
      m.colour = outcomeColour(row.outcome);  // no text: rviz ignores it on a sphere list, with a warning
      it = outcomes.emplace(row.outcome, m).first;
    }
    it->second.points.push_back(row.target_m);
    const Rgba colour = outcomeColour(row.outcome);
    if (row.joint_goal) {
      const Isometry T = kinematics.forward(*row.joint_goal);
      const Eigen::Vector3d tip = T * config.tip_in_flange_m;
      poses.points.push_back(T.translation());
      poses.points.push_back(tip);
      poses.colours.push_back(colour);
      poses.colours.push_back(colour);
    }
    if (row.outcome != ProbeOutcome::kSkipped) {
      const Eigen::Vector3d from =
          approach_tip ? *approach_tip : Eigen::Vector3d(row.target_m + config.approach_distance_m * row.normal);
      approaches.points.push_back(from);
      approaches.points.push_back(row.target_m);
      approaches.colours.push_back(colour);
      approaches.colours.push_back(colour);
    }
  }
};

// The legend: beyond the last plant (most negative y, the plant side), top down, a sphere and a name each.
void appendOutcomeLegend(const std::vector<PlantBox>& boxes, const JobMarkerConfig& config,
                         std::vector<MarkerData>& out) {
  Eigen::Vector3d corner = boxes.front().min_m;
  double top = boxes.front().max_m.z();
  for (const PlantBox& b : boxes) {
    corner = corner.cwiseMin(b.min_m);
    top = std::max(top, b.max_m.z());
  }
  const Eigen::Vector3d at(corner.x(), corner.y() - 0.12, top + 0.10);
  constexpr ProbeOutcome kAll[] = {ProbeOutcome::kProbed,          ProbeOutcome::kSkipped,
                                   ProbeOutcome::kUnreachable,     ProbeOutcome::kNoPath,
                                   ProbeOutcome::kExecutionFailed, ProbeOutcome::kInstrumentFailed};
  MarkerData spheres;
  spheres.ns = job_markers::kOutcomeLegend;
  spheres.id = 100;
  spheres.type = MarkerType::kSphereList;
  spheres.scale = Eigen::Vector3d::Constant(2.0 * config.outcome_size_m);
  int row = 0;
  for (ProbeOutcome o : kAll) {
    const Eigen::Vector3d p = at - Eigen::Vector3d(0.0, 0.0, 0.035 * row);
    spheres.points.push_back(p);
    spheres.colours.push_back(outcomeColour(o));
    MarkerData name;
    name.ns = job_markers::kOutcomeLegend;
    name.id = static_cast<int>(o);
    name.type = MarkerType::kText;
    name.position = p - Eigen::Vector3d(0.0, 0.09, 0.0);  // to the right of its sphere, seen from the plant side
    name.scale = Eigen::Vector3d::Constant(0.025);
    name.colour = {0.9f, 0.9f, 0.9f, 1.0f};
    name.text = toString(o);
    out.push_back(std::move(name));
    ++row;
  }
  out.push_back(std::move(spheres));
}

// A tip path as one line strip.
MarkerData pathLine(const char* ns, const std::vector<Eigen::Vector3d>& tips, const Rgba& colour,
                    const JobMarkerConfig& config) {
  MarkerData line;
  line.ns = ns;
  line.type = MarkerType::kLineStrip;
  line.scale = Eigen::Vector3d::Constant(config.path_width_m);
  line.colour = colour;
  line.points = tips;
  return line;
}

}  // namespace

JobMarkers::JobMarkers(const JobMarkerConfig& config) : config_(config) {}

void JobMarkers::setPlants(const std::vector<PlantBox>& boxes) { boxes_ = boxes; }

void JobMarkers::setSegmentation(int plant_id, const std::vector<Eigen::Vector3f>& points,
                                 const std::vector<int>& labels, const std::vector<ProbeTarget>& candidates) {
  Plant& plant = plants_[plant_id];
  plant.points = points;
  plant.labels = labels;
  plant.candidates = candidates;
}

void JobMarkers::setSegmentation(int plant_id, const LeafSegmentation& segmentation) {
  std::vector<Eigen::Vector3f> points;
  if (segmentation.cloud) {
    points.reserve(segmentation.cloud->size());
    for (const auto& p : *segmentation.cloud) points.emplace_back(p.x, p.y, p.z);
  }
  setSegmentation(plant_id, points, segmentation.labels, segmentation.candidates);
}

void JobMarkers::addAttempt(const ProbeAttempt& attempt, const AttemptMotion& motion) {
  Attempt& a = attempts_[attempt.key()];
  a.row = attempt;
  a.approach_tip.reset();
  if (motion.q_approach) a.approach_tip = kinematics_.forward(*motion.q_approach) * config_.tip_in_flange_m;
  if (!motion.path.empty()) probe_path_ = tipPath(motion.path);
}

void JobMarkers::setCurrentPath(const std::vector<JointVector>& path) { current_path_ = tipPath(path); }

void JobMarkers::clear() {
  boxes_.clear();
  plants_.clear();
  attempts_.clear();
  current_path_.clear();
  probe_path_.clear();
}

std::vector<Eigen::Vector3d> JobMarkers::tipPath(const std::vector<JointVector>& path) const {
  std::vector<Eigen::Vector3d> tips;
  const int n = std::max(1, config_.path_samples_per_segment);
  for (size_t s = 0; s < path.size(); ++s) {
    const int samples = s + 1 < path.size() ? n : 1;
    for (int i = 0; i < samples; ++i) {
      const JointVector q =
          s + 1 < path.size() ? JointVector(path[s] + (path[s + 1] - path[s]) * (static_cast<double>(i) / n)) : path[s];
      tips.push_back(kinematics_.forward(q) * config_.tip_in_flange_m);
    }
  }
  return tips;
}

std::vector<MarkerData> JobMarkers::markers() const {
  std::vector<MarkerData> out;
  appendPlantBoxes(boxes_, config_, out);
  for (const auto& [plant_id, plant] : plants_) {
    if (!plant.points.empty() && plant.labels.size() == plant.points.size()) {
      appendSegments(plant_id, plant.points, plant.labels, config_, out);
    }
    if (!plant.candidates.empty()) appendCandidates(plant_id, plant.candidates, config_, out);
  }
  AttemptMarkers attempts(config_);
  for (const auto& [key, a] : attempts_) attempts.add(a.row, a.approach_tip, kinematics_, config_);
  for (auto& [outcome, m] : attempts.outcomes) out.push_back(std::move(m));
  if (!boxes_.empty()) appendOutcomeLegend(boxes_, config_, out);
  if (!attempts.poses.points.empty()) out.push_back(std::move(attempts.poses));
  if (!attempts.approaches.points.empty()) out.push_back(std::move(attempts.approaches));
  if (current_path_.size() >= 2) {
    out.push_back(pathLine(job_markers::kCurrentPath, current_path_, {0.0f, 0.9f, 1.0f, 1.0f}, config_));
  }
  if (probe_path_.size() >= 2) {
    out.push_back(pathLine(job_markers::kProbePath, probe_path_, {1.0f, 0.84f, 0.0f, 1.0f}, config_));
  }
  return out;
}

}  // namespace leaf_probe
