#include "leaf_probe/probing/job_report.h"

#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <fstream>
#include <map>
#include <numeric>
#include <sstream>

namespace leaf_probe {

namespace {

std::string line(const char* format, ...) __attribute__((format(printf, 1, 2)));
std::string line(const char* format, ...) {
  char buffer[512];
  va_list args;
  va_start(args, format);
  std::vsnprintf(buffer, sizeof(buffer), format, args);
  va_end(args);
  return std::string(buffer) + "\n";
}

struct Figures {
  Distribution total, connect, search, smoothing, tool, elbow, position_mm, angle_deg;
  std::map<std::string, size_t> outcomes;
  size_t scored = 0;
};

Figures figuresOf(const ProbeJobSummary& s) {
  Figures f;
  std::vector<double> total, connect, search, smoothing, tool, elbow, position_mm, angle_deg;
  for (const ProbeAttempt& a : s.attempts) {
    ++f.outcomes[toString(a.outcome)];
    if (a.outcome != ProbeOutcome::kProbed) continue;
    total.push_back(a.planning.total_ms);
    connect.push_back(a.planning.connect_ms);
    search.push_back(a.planning.search_ms);
    smoothing.push_back(a.planning.smoothing_ms);
    tool.push_back(a.tool_travel_m);
    elbow.push_back(a.elbow_travel_m);
    if (a.position_error_m && a.angle_error_deg) {
      position_mm.push_back(*a.position_error_m * 1e3);
      angle_deg.push_back(*a.angle_error_deg);
    }
  }
  f.total = distributionOf(total);
  f.connect = distributionOf(connect);
  f.search = distributionOf(search);
  f.smoothing = distributionOf(smoothing);
  f.tool = distributionOf(tool);
  f.elbow = distributionOf(elbow);
  f.position_mm = distributionOf(position_mm);
  f.angle_deg = distributionOf(angle_deg);
  f.scored = position_mm.size();
  return f;
}

void jsonDistribution(std::ostream& os, const char* name, const Distribution& d, bool comma = true) {
  os << "\"" << name << "\": {\"count\": " << d.count << ", \"median\": " << d.median << ", \"p95\": " << d.p95
     << ", \"mean\": " << d.mean << ", \"max\": " << d.max << "}" << (comma ? ", " : "");
}

}  // namespace

Distribution distributionOf(std::vector<double> values) {
  Distribution d;
  d.count = values.size();
  if (values.empty()) return d;
  std::sort(values.begin(), values.end());
  auto at = [&](double q) {
    return values[std::min(values.size() - 1, static_cast<size_t>(q * (values.size() - 1) + 0.5))];
  };
  d.median = at(0.5);
  d.p95 = at(0.95);
  d.mean = std::accumulate(values.begin(), values.end(), 0.0) / values.size();
  d.max = values.back();
  return d;
}

std::string formatJobReport(const ProbeJobSummary& s, const JobAudit& audit, const std::string& scene,
                            const std::string& probe) {
  const Figures f = figuresOf(s);
  std::string out;
  out += line("== leaf_probe job summary: scene %s, probe %s", scene.c_str(), probe.c_str());
  out += line("mapping        %zu points (2 mm map), %.1f s; fused obstacle cloud %zu points", s.map_points,
              s.mapping_s, s.fused_points);
  out += line("plants         %zu separated by k-means in %.1f ms (paper ~200 ms)", s.plants.size(),
              s.plant_separation_ms);
  for (size_t i = 0; i < s.plants.size(); ++i) {
    const PlantResult& p = s.plants[i];
    out += line("  plant %d      %zu scan lines, %zu points, %zu leaf segments, %zu candidates, segmentation %.0f ms",
                p.box.id, p.scan_lines, p.scan_points, p.segmentation.segments.size(), p.segmentation.candidates.size(),
                i < s.leaf_segmentation_ms.size() ? s.leaf_segmentation_ms[i] : 0.0);
  }
  out += line("segments       %zu probed of %zu found (paper: 16 of 35)", s.segments_probed, s.segments);
  std::string outcomes;
  for (const auto& [name, n] : f.outcomes) outcomes += " " + name + " " + std::to_string(n);
  out += line("attempts       %zu:%s", s.attempts.size(), outcomes.c_str());
  out += line("planning ms    total median %.3f p95 %.3f mean %.3f (paper mean 416)", f.total.median, f.total.p95,
              f.total.mean);
  out += line("  stages mean  connect %.3f / search %.3f / smoothing %.3f (paper 139 / 1.2 / 277)", f.connect.mean,
              f.search.mean, f.smoothing.mean);
  out += line("travel m       tool mean %.2f, elbow mean %.2f per move (paper 1.06 / 0.92)", f.tool.mean, f.elbow.mean);
  if (f.scored > 0) {
    out += line(
        "probing error  position mean %.3f mm (max %.3f), angle mean %.3f deg (max %.3f) over %zu probes "
        "(paper 1.5 mm, 0.84 deg)",
        f.position_mm.mean, f.position_mm.max, f.angle_deg.mean, f.angle_deg.max, f.scored);
  }
  out += line(
      "collisions     %zu of %zu executed paths touch the true scene (%zu samples audited); %zu planned "
      "paths refused by the validator",
      audit.colliding_paths, audit.paths, audit.samples, s.validator_rejections);
  out += line("run time       %.1f s", audit.hardware_seconds);
  return out;
}

Status writeJobSummaryJson(const ProbeJobSummary& s, const JobAudit& audit, const std::string& path,
                           const std::string& extra_fields) {
  const Figures f = figuresOf(s);
  std::ofstream os(path);
  if (!os) return Error{path + ": cannot write"};
  os << "{\"plants\": " << s.plants.size() << ", \"segments\": " << s.segments
     << ", \"segments_probed\": " << s.segments_probed << ", \"attempts\": " << s.attempts.size()
     << ", \"outcomes\": {";
  bool first = true;
  for (const auto& [name, n] : f.outcomes) {
    os << (first ? "" : ", ") << "\"" << name << "\": " << n;
    first = false;
  }
  os << "}, \"map_points\": " << s.map_points << ", \"fused_points\": " << s.fused_points
     << ", \"mapping_s\": " << s.mapping_s << ", \"plant_separation_ms\": " << s.plant_separation_ms
     << ", \"scanning_s\": " << s.scanning_s << ", \"probing_s\": " << s.probing_s << ", \"leaf_segmentation_ms\": [";
  for (size_t i = 0; i < s.leaf_segmentation_ms.size(); ++i) os << (i ? ", " : "") << s.leaf_segmentation_ms[i];
  os << "], \"planning_ms\": {";
  jsonDistribution(os, "total", f.total);
  jsonDistribution(os, "connect", f.connect);
  jsonDistribution(os, "search", f.search);
  jsonDistribution(os, "smoothing", f.smoothing, false);
  os << "}, \"travel_m\": {";
  jsonDistribution(os, "tool", f.tool);
  jsonDistribution(os, "elbow", f.elbow, false);
  os << "}, \"probing_error\": {";
  jsonDistribution(os, "position_mm", f.position_mm);
  jsonDistribution(os, "angle_deg", f.angle_deg, false);
  os << "}, \"audit\": {\"paths\": " << audit.paths << ", \"samples\": " << audit.samples
     << ", \"colliding_paths\": " << audit.colliding_paths << ", \"validator_rejections\": " << s.validator_rejections
     << "}, \"run_s\": " << audit.hardware_seconds;
  if (!extra_fields.empty()) os << ", " << extra_fields;
  os << "}\n";
  if (!os) return Error{path + ": write failed"};
  return Status::Ok();
}

}  // namespace leaf_probe
