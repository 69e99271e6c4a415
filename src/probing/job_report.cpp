#include "leaf_probe/probing/job_report.h"

#include <algorithm>
#include <cctype>
#include <cstdarg>
#include <cstdio>
#include <fstream>
#include <map>
#include <numeric>
#include <set>
#include <sstream>

#include "leaf_probe/common/format.h"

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
  Distribution total, connect, search, smoothing, tool, elbow, position_mm, angle_deg, motion;
  double tool_total_m = 0.0, motion_total_s = 0.0;
  size_t long_moves = 0;
  std::map<std::string, size_t> outcomes;
  size_t scored = 0;
};

Figures figuresOf(const ProbeJobSummary& s) {
  Figures f;
  std::vector<double> total, connect, search, smoothing, tool, elbow, position_mm, angle_deg, motion;
  for (const ProbeAttempt& a : s.attempts) {
    ++f.outcomes[toString(a.outcome)];
    if (a.outcome != ProbeOutcome::kProbed) continue;
    total.push_back(a.planning.total_ms);
    connect.push_back(a.planning.connect_ms);
    search.push_back(a.planning.search_ms);
    smoothing.push_back(a.planning.smoothing_ms);
    tool.push_back(a.tool_travel_m);
    elbow.push_back(a.elbow_travel_m);
    motion.push_back(a.motion_s);
    f.tool_total_m += a.tool_travel_m;
    f.motion_total_s += a.motion_s;
    f.long_moves += !a.long_move.empty();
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
  f.motion = distributionOf(motion);
  f.position_mm = distributionOf(position_mm);
  f.angle_deg = distributionOf(angle_deg);
  f.scored = position_mm.size();
  return f;
}

Json jsonDistribution(const Distribution& d) {
  return Json{{"count", d.count}, {"median", d.median}, {"p95", d.p95}, {"mean", d.mean}, {"max", d.max}};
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
  // A degraded job says so first: what was lost or blocked, before any figure that it makes look better than it is.
  if (!s.warnings.empty()) {
    out += line("DEGRADED       %zu warning(s):", s.warnings.size());
    for (const std::string& w : s.warnings) out += "  ! " + w + "\n";
  }
  out += line("mapping        %zu points (2 mm map), %.1f s; fused obstacle cloud %zu points", s.map_points,
              s.mapping_s, s.fused_points);
  out += line("plants         %zu separated by k-means in %.1f ms (paper ~200 ms)", s.plants.size(),
              s.plant_separation_ms);
  for (size_t i = 0; i < s.plants.size(); ++i) {
    const PlantResult& p = s.plants[i];
    out += line("  plant %d      %zu scan lines, %zu points, %zu leaf segments, %zu candidates, segmentation %.0f ms",
                p.box.id, p.scan_lines, p.scan_points, p.segmentation.segments.size(), p.segmentation.candidates.size(),
                i < s.leaf_segmentation_ms.size() ? s.leaf_segmentation_ms[i] : 0.0);
    if (p.shadow_points > 0) {
      out += line(
          "               %zu obstacle points fill space behind its surfaces that no line's ray passed and the "
          "Kinect did not see (not probed through; %zu more cells the Kinect saw free)",
          p.shadow_points, p.shadow_seen_by_kinect);
    }
    if (p.unobserved_points > 0) {
      out += line("               %.0f mm of passes unobserved, blocked by %zu obstacle points", p.unobserved_m * 1e3,
                  p.unobserved_points);
    }
    const ExtraViewsResult& x = p.extra_views;
    if (x.candidates > 0) {
      std::string segments;
      if (x.segments_before >= 0) {
        std::set<uint32_t> with_candidates;
        for (const auto& c : p.segmentation.candidates) with_candidates.insert(c.segment);
        segments = "; segments " + std::to_string(x.segments_before) + " -> " +
                   std::to_string(p.segmentation.segments.size()) + ", with a candidate " +
                   std::to_string(x.segments_with_candidates_before) + " -> " + std::to_string(with_candidates.size());
      }
      out += line(
          "               extra views: %zu of %zu candidate sweeps, %.1f s, +%zu points; map area unseen by "
          "the scan %.0f -> %.0f cm^2%s",
          x.swept, x.candidates, x.motion_s, x.points, x.unseen_before_m2 * 1e4, x.unseen_after_m2 * 1e4,
          segments.c_str());
    }
    const ReachSweepsResult& r = p.reach_sweeps;
    if (r.too_deep > 0) {
      out += line(
          "               last time's leaves: %zu of %zu beyond the top passes' range, %zu lowered sweep(s), "
          "%.1f s, +%zu points",
          r.too_deep, r.leaves, r.swept, r.motion_s, r.points);
    }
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
  out += line("order          %s; tool travel total %.2f m, per move median %.2f p95 %.2f max %.2f; %zu long moves",
              toString(s.order), f.tool_total_m, f.tool.median, f.tool.p95, f.tool.max, f.long_moves);
  out +=
      line("motion s       probe moves total %.1f, per move mean %.2f p95 %.2f (estimate, UR10 limits); whole job %.1f",
           f.motion_total_s, f.motion.mean, f.motion.p95, s.robot_motion_s);
  if (f.scored > 0) {
    out += line(
        "probing error  position mean %.3f mm (max %.3f), angle mean %.3f deg (max %.3f) over %zu probes "
        "(paper 1.5 mm, 0.84 deg)",
        f.position_mm.mean, f.position_mm.max, f.angle_deg.mean, f.angle_deg.max, f.scored);
  }
  if (const LeafCoverageScore& c = audit.leaf_coverage; c.scored) {
    auto share = [](size_t k, size_t n) { return n > 0 ? 100.0 * static_cast<double>(k) / n : 0.0; };
    out += line(
        "true leaves    %zu over %.0f cm^2: %zu with a candidate (%.0f %%), %zu probed (%.0f %%); leaf area "
        "seen %.0f %% of %.0f cm^2 (simulation)",
        c.leaves, c.min_leaf_area_m2 * 1e4, c.leaves_with_candidate, share(c.leaves_with_candidate, c.leaves),
        c.leaves_probed, share(c.leaves_probed, c.leaves),
        c.leaf_area_m2 > 0.0 ? 100.0 * c.leaf_area_seen_m2 / c.leaf_area_m2 : 0.0, c.leaf_area_m2 * 1e4);
    if (c.steep_probes > 0) {
      out += line("               %zu probes on leaves slanted over %.0f deg: angle error median %.2f, max %.2f deg",
                  c.steep_probes, c.steep_slant_deg, c.steep_angle_error_median_deg, c.steep_angle_error_max_deg);
    }
  }
  out += line(
      "collisions     %zu of %zu executed paths touch the true scene (%zu samples audited); %zu planned "
      "paths refused by the validator",
      audit.colliding_paths, audit.paths, audit.samples, s.validator_rejections);
  if (audit.clock_seconds > 0.0 && audit.hardware_seconds > 0.0) {
    out += line("run time       %.1f s wall, %.1f s on the robot's clock (real-time factor %.2f)",
                audit.hardware_seconds, audit.clock_seconds, audit.clock_seconds / audit.hardware_seconds);
  } else {
    out += line("run time       %.1f s", audit.hardware_seconds);
  }
  return out;
}

Json jobSummaryJson(const ProbeJobSummary& s, const JobAudit& audit, const Json& extra_fields) {
  const Figures f = figuresOf(s);
  Json j;
  j["plants"] = s.plants.size();
  j["segments"] = s.segments;
  j["segments_probed"] = s.segments_probed;
  j["attempts"] = s.attempts.size();
  j["outcomes"] = Json::object();
  for (const auto& [name, n] : f.outcomes) j["outcomes"][name] = n;
  j["map_points"] = s.map_points;
  j["fused_points"] = s.fused_points;
  j["mapping_s"] = s.mapping_s;
  j["plant_separation_ms"] = s.plant_separation_ms;
  j["scanning_s"] = s.scanning_s;
  j["probing_s"] = s.probing_s;
  j["leaf_segmentation_ms"] = s.leaf_segmentation_ms;
  j["planning_ms"] = {{"total", jsonDistribution(f.total)},
                      {"connect", jsonDistribution(f.connect)},
                      {"search", jsonDistribution(f.search)},
                      {"smoothing", jsonDistribution(f.smoothing)}};
  j["travel_m"] = {{"tool", jsonDistribution(f.tool)},
                   {"elbow", jsonDistribution(f.elbow)},
                   {"tool_total", f.tool_total_m},
                   {"long_moves", f.long_moves}};
  j["order"] = toString(s.order);
  j["order_unplaced"] = s.order_unplaced;
  j["order_ms"] = s.order_ms;
  j["motion_s"] = {{"total", f.motion_total_s}, {"mean", f.motion.mean}, {"p95", f.motion.p95},
                   {"median", f.motion.median}, {"max", f.motion.max},   {"job_total", s.robot_motion_s}};
  j["probing_error"] = {{"position_mm", jsonDistribution(f.position_mm)}, {"angle_deg", jsonDistribution(f.angle_deg)}};
  j["audit"] = {{"paths", audit.paths},
                {"samples", audit.samples},
                {"colliding_paths", audit.colliding_paths},
                {"validator_rejections", s.validator_rejections}};
  if (const LeafCoverageScore& c = audit.leaf_coverage; c.scored) {
    j["leaf_coverage"] = {{"min_leaf_area_m2", c.min_leaf_area_m2},
                          {"leaves", c.leaves},
                          {"leaves_with_candidate", c.leaves_with_candidate},
                          {"leaves_probed", c.leaves_probed},
                          {"leaf_area_m2", c.leaf_area_m2},
                          {"leaf_area_seen_m2", c.leaf_area_seen_m2},
                          {"seen_within_m", c.seen_within_m},
                          {"steep_slant_deg", c.steep_slant_deg},
                          {"steep_probes", c.steep_probes},
                          {"steep_angle_error_median_deg", c.steep_angle_error_median_deg},
                          {"steep_angle_error_max_deg", c.steep_angle_error_max_deg}};
  }
  j["run_s"] = audit.hardware_seconds;
  j["clock_s"] = audit.clock_seconds;
  j["real_time_factor"] =
      audit.clock_seconds > 0.0 && audit.hardware_seconds > 0.0 ? audit.clock_seconds / audit.hardware_seconds : 0.0;
  j["transport"] = s.transport;
  j["extra_views"] = Json::array();
  for (const PlantResult& p : s.plants) {
    const ExtraViewsResult& x = p.extra_views;
    j["extra_views"].push_back({{"plant", p.box.id},
                                {"candidates", x.candidates},
                                {"tried", x.tried},
                                {"swept", x.swept},
                                {"points", x.points},
                                {"motion_s", x.motion_s},
                                {"unseen_before_m2", x.unseen_before_m2},
                                {"unseen_after_m2", x.unseen_after_m2},
                                {"segments_before", x.segments_before},
                                {"segments_with_candidates_before", x.segments_with_candidates_before}});
  }
  j["reach_sweeps"] = Json::array();
  for (const PlantResult& p : s.plants) {
    const ReachSweepsResult& r = p.reach_sweeps;
    j["reach_sweeps"].push_back({{"plant", p.box.id},
                                 {"leaves", r.leaves},
                                 {"too_deep", r.too_deep},
                                 {"swept", r.swept},
                                 {"points", r.points},
                                 {"motion_s", r.motion_s}});
  }
  j["unobserved"] = Json::array();
  for (const PlantResult& p : s.plants) {
    j["unobserved"].push_back({{"plant", p.box.id},
                               {"length_m", p.unobserved_m},
                               {"points", p.unobserved_points},
                               {"shadow_points", p.shadow_points},
                               {"shadow_seen_by_kinect", p.shadow_seen_by_kinect}});
  }
  // "warnings": what the job lost or could not do (ProbeJobSummary::warnings); "degraded": the list is not empty.
  j["degraded"] = !s.warnings.empty();
  j["warnings"] = s.warnings;
  if (extra_fields.is_object()) {
    for (const auto& [key, value] : extra_fields.items()) j[key] = value;
  }
  return j;
}

Status writeJobSummaryJson(const ProbeJobSummary& s, const JobAudit& audit, const std::string& path,
                           const Json& extra_fields) {
  return writeJsonFile(path, jobSummaryJson(s, audit, extra_fields));
}

}  // namespace leaf_probe

namespace leaf_probe {

namespace {

double medianOf(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

bool contains(const std::string& text, const char* what) { return text.find(what) != std::string::npos; }

/// The number right after `prefix` in `text`, or empty.
std::string numberAfter(const std::string& text, const std::string& prefix) {
  const size_t at = text.find(prefix);
  if (at == std::string::npos) return "";
  size_t end = at + prefix.size();
  while (end < text.size() && std::isdigit(static_cast<unsigned char>(text[end]))) ++end;
  return text.substr(at + prefix.size(), end - at - prefix.size());
}

constexpr size_t kReasonWidth = 28;

}  // namespace

std::vector<std::string> outlierFlags(const std::vector<ProbeAttempt>& attempts, const OutlierRule& rule) {
  std::vector<double> tool, elbow;
  for (const ProbeAttempt& a : attempts) {
    if (a.outcome != ProbeOutcome::kProbed) continue;
    tool.push_back(a.tool_travel_m);
    elbow.push_back(a.elbow_travel_m);
  }
  const double tool_limit = std::min(rule.median_factor * medianOf(tool), rule.absolute_m);
  const double elbow_limit = std::min(rule.median_factor * medianOf(elbow), rule.absolute_m);
  std::vector<std::string> flags(attempts.size());
  for (size_t i = 0; i < attempts.size(); ++i) {
    const ProbeAttempt& a = attempts[i];
    if (a.outcome != ProbeOutcome::kProbed) continue;
    std::string flag;
    if (a.tool_travel_m > tool_limit)
      flag = "tool " + formatFixed(a.tool_travel_m, 2) + " m > " + formatFixed(tool_limit, 2);
    if (a.elbow_travel_m > elbow_limit) {
      flag += (flag.empty() ? "" : ", ") + std::string("elbow ") + formatFixed(a.elbow_travel_m, 2) + " m > " +
              formatFixed(elbow_limit, 2);
    }
    flags[i] = flag;
  }
  return flags;
}

std::string shortReason(const ProbeAttempt& a) {
  const std::string& r = a.reason;
  std::string out;
  switch (a.outcome) {
    case ProbeOutcome::kProbed: {
      const std::string route = contains(r, "(direct)") ? "direct" : contains(r, "(via home)") ? "via home" : "roadmap";
      const std::string waypoints = numberAfter(r, "path of ");
      out = waypoints.empty() ? route : route + ", " + waypoints + " waypoints";
      break;
    }
    case ProbeOutcome::kSkipped:
      out = r.rfind("not needed", 0) == 0 ? "not needed: segment probed" : r;
      break;
    case ProbeOutcome::kUnreachable:
      if (contains(r, "no IK solution")) {
        out = "no IK solution";
      } else if (contains(r, "in collision")) {
        out = "every IK solution collides";
      } else {
        out = r;
      }
      break;
    case ProbeOutcome::kNoPath: {
      for (const char* status : {"start not connected", "goal not connected", "start in collision", "goal in collision",
                                 "no path", "invalid input"}) {
        if (r.rfind(status, 0) == 0) out = status;
      }
      if (out.empty()) out = r.rfind("validator rejected", 0) == 0 ? "validator rejected path" : r;
      // "... (4 probing poses tried)": keep the count.
      const size_t at = r.rfind(" probing poses tried");
      if (at != std::string::npos) {
        size_t begin = at;
        while (begin > 0 && std::isdigit(static_cast<unsigned char>(r[begin - 1]))) --begin;
        if (begin < at) out += ", " + r.substr(begin, at - begin) + " poses";
      }
      break;
    }
    case ProbeOutcome::kExecutionFailed:
    case ProbeOutcome::kInstrumentFailed:
      out = r;
      break;
  }
  if (out.size() > kReasonWidth) out = out.substr(0, kReasonWidth - 3) + "...";
  return out;
}

std::string formatOutcomeTable(const std::vector<ProbeAttempt>& attempts, const OutlierRule& rule) {
  const std::vector<std::string> flags = outlierFlags(attempts, rule);
  const size_t flagged =
      static_cast<size_t>(std::count_if(flags.begin(), flags.end(), [](const std::string& f) { return !f.empty(); }));
  std::string out;
  out += line("== probe attempts: %zu rows (row k = line k+1 of probe_attempts.csv), %zu flagged", attempts.size(),
              flagged);
  out += line("   ! = outlier: tool or elbow travel > %.3g x the median of the probed moves, or > %.3g m",
              rule.median_factor, rule.absolute_m);
  out += line("%4s %5s %4s %4s  %-16s %-*s %8s %7s %7s %7s %7s  %s", "row", "plant", "seg", "cand", "outcome",
              static_cast<int>(kReasonWidth), "reason", "plan_ms", "tool_m", "elbow_m", "pos_mm", "ang_deg", "flag");
  for (size_t i = 0; i < attempts.size(); ++i) {
    const ProbeAttempt& a = attempts[i];
    const bool probed = a.outcome == ProbeOutcome::kProbed;
    const bool planned = probed || a.outcome == ProbeOutcome::kNoPath || a.outcome == ProbeOutcome::kExecutionFailed;
    const std::string plan = planned ? formatFixed(a.planning.total_ms, 2) : "-";
    const std::string tool = probed ? formatFixed(a.tool_travel_m, 2) : "-";
    const std::string elbow = probed ? formatFixed(a.elbow_travel_m, 2) : "-";
    const std::string pos = a.position_error_m ? formatFixed(*a.position_error_m * 1e3, 3) : "-";
    const std::string ang = a.angle_error_deg ? formatFixed(*a.angle_error_deg, 2) : "-";
    const std::string flag = flags[i].empty() ? "" : "! " + flags[i];
    std::string row = line("%4zu %5d %4d %4d  %-16s %-*s %8s %7s %7s %7s %7s  %s", i + 1, a.plant_id, a.segment_id,
                           a.candidate_id, toString(a.outcome), static_cast<int>(kReasonWidth), shortReason(a).c_str(),
                           plan.c_str(), tool.c_str(), elbow.c_str(), pos.c_str(), ang.c_str(), flag.c_str());
    // No trailing blanks on rows without a flag.
    while (row.size() > 1 && row[row.size() - 2] == ' ') row.erase(row.size() - 2, 1);
    out += row;
  }
  return out;
}

std::string formatOutliers(const std::vector<ProbeAttempt>& attempts, const OutlierRule& rule) {
  const std::vector<std::string> flags = outlierFlags(attempts, rule);
  const size_t n =
      static_cast<size_t>(std::count_if(flags.begin(), flags.end(), [](const std::string& f) { return !f.empty(); }));
  std::string out = line("outliers       %s (tool or elbow travel > %gx the median of the probed moves or > %g m)%s",
                         n == 0 ? "none" : (std::to_string(n) + " probed moves").c_str(), rule.median_factor,
                         rule.absolute_m, n == 0 ? "" : ":");
  for (size_t i = 0; i < flags.size(); ++i) {
    if (flags[i].empty()) continue;
    out += line("  row %4zu     plant %d segment %-3d %s", i + 1, attempts[i].plant_id, attempts[i].segment_id,
                flags[i].c_str());
  }
  return out;
}

}  // namespace leaf_probe

namespace leaf_probe {

std::string formatSegmentProgress(size_t k, size_t n, int plant_id, int segment_id,
                                  const std::vector<ProbeAttempt>& rows, size_t candidates, bool probed,
                                  double elapsed_s) {
  size_t tried = 0, unreachable = 0, no_path = 0;
  const ProbeAttempt* success = nullptr;
  for (const ProbeAttempt& a : rows) {
    if (a.outcome == ProbeOutcome::kSkipped) continue;  // recorded for completeness; its pass-1 try counts below
    ++tried;
    if (a.outcome == ProbeOutcome::kUnreachable) ++unreachable;
    if (a.outcome == ProbeOutcome::kNoPath || a.outcome == ProbeOutcome::kExecutionFailed) ++no_path;
    if (a.outcome == ProbeOutcome::kProbed) success = &a;
  }
  // Skipped rows are candidates pass 1 tried before another candidate of the segment succeeded.
  for (const ProbeAttempt& a : rows) tried += a.outcome == ProbeOutcome::kSkipped;
  const std::string of = std::to_string(tried) + " of " + std::to_string(candidates) + " tried";
  std::string outcome, what;
  if (candidates == 0) {
    outcome = "no candidates";
  } else if (probed && success) {
    outcome = "probed";
    what = "candidate " + std::to_string(success->candidate_id) + " (" + of + "), plan " +
           formatFixed(success->planning.total_ms, 1) + " ms, tool " + formatFixed(success->tool_travel_m, 2) + " m";
  } else if (probed || tried == 0) {
    outcome = probed ? "probed" : "not probed";
    what = "recorded by an earlier run";
  } else if (no_path == 0) {
    outcome = "unreachable";
    what = of + ": none has a collision-free probing pose";
  } else {
    outcome = "blocked";
    what = of + ": " + std::to_string(no_path) + " without a collision-free path";
    if (unreachable > 0) what += ", " + std::to_string(unreachable) + " without a collision-free pose";
  }
  const double remaining_s = k > 0 ? elapsed_s / static_cast<double>(k) * static_cast<double>(n - std::min(k, n)) : 0;
  const int width = static_cast<int>(std::to_string(n).size());
  char head[128];
  std::snprintf(head, sizeof(head), "segment %*zu/%zu  plant %d seg %2d  %-11s", width, k, n, plant_id, segment_id,
                outcome.c_str());
  std::string out = head;
  if (!what.empty()) out += " " + what;
  out += " | " + formatFixed(elapsed_s, 0) + " s, ~" + formatFixed(remaining_s, 0) + " s left";
  return out;
}

}  // namespace leaf_probe
