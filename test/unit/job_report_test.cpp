// The human-facing parts of a job's results: the outcome table of summary.txt (one row per attempt, outliers
// flagged by the stated rule), the short reasons, the one-line-per-segment progress, and the leaf segmentation
// files the report draws Figure 10 from.
#include "leaf_probe/probing/job_report.h"

#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "leaf_probe/probing/segmentation_export.h"

namespace leaf_probe {
namespace {

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

ProbeAttempt probed(int segment, double tool_m, double elbow_m, double planning_ms) {
  ProbeAttempt a;
  a.plant_id = 1;
  a.segment_id = segment;
  a.candidate_id = 10 + segment;
  a.outcome = ProbeOutcome::kProbed;
  a.reason = "probed; planned path of 3 waypoints";
  a.planning = {planning_ms / 2, 0.01, planning_ms / 2 - 0.01, planning_ms};
  a.tool_travel_m = tool_m;
  a.elbow_travel_m = elbow_m;
  a.position_error_m = 0.00125;
  a.angle_error_deg = 0.75;
  return a;
}

ProbeAttempt failed(ProbeOutcome outcome, const std::string& reason) {
  ProbeAttempt a;
  a.plant_id = 2;
  a.segment_id = 4;
  a.candidate_id = 7;
  a.outcome = outcome;
  a.reason = reason;
  a.planning.total_ms = outcome == ProbeOutcome::kNoPath ? 12.5 : 0.0;
  a.tool_travel_m = 99.0;  // never a move: must not be flagged or shown
  return a;
}

// The case: one move with 6.4 m of tool travel among ~1 m moves.
std::vector<ProbeAttempt> jobWithOneLongMove() {
  return {probed(0, 0.8, 0.3, 1.5),  probed(1, 1.0, 0.4, 2.5), failed(ProbeOutcome::kUnreachable, "unreachable: x"),
          probed(2, 0.9, 0.35, 3.5), probed(3, 6.4, 0.5, 5.5), probed(4, 1.1, 0.45, 4.5)};
}

TEST(OutlierFlags, FlagsTheLongMoveOnlyAboveTheAbsoluteLimit) {
  const auto flags = outlierFlags(jobWithOneLongMove());
  ASSERT_EQ(flags.size(), 6u);
  for (size_t i = 0; i < flags.size(); ++i) {
    if (i == 4) {
      // Median 0.95 m x 3 = 2.85 m > 2 m: the absolute limit applies.
      EXPECT_EQ(flags[i], "tool 6.40 m > 2.00");
    } else {
      EXPECT_EQ(flags[i], "") << i;
    }
  }
}

TEST(OutlierFlags, FlagsMovesFarAboveTheMedianAndElbowToo) {
  std::vector<ProbeAttempt> a = {probed(0, 0.2, 0.10, 1), probed(1, 0.26, 0.13, 1), probed(2, 0.3, 0.11, 1),
                                 probed(3, 1.0, 0.50, 1)};
  // Medians 0.28 m (tool) and 0.12 m (elbow): limits 0.84 m and 0.36 m.
  const auto flags = outlierFlags(a);
  EXPECT_EQ(flags[3], "tool 1.00 m > 0.84, elbow 0.50 m > 0.36");
  EXPECT_EQ(flags[0] + flags[1] + flags[2], "");
  OutlierRule loose;
  loose.median_factor = 4.0;
  EXPECT_EQ(outlierFlags(a, loose)[3], "elbow 0.50 m > 0.48");
}

TEST(OutlierFlags, FailedAttemptsAreNeverMoves) {
  const auto flags = outlierFlags({failed(ProbeOutcome::kNoPath, "no path: x"), probed(0, 0.5, 0.2, 1)});
  EXPECT_EQ(flags[0], "");
  EXPECT_EQ(flags[1], "");
}

TEST(ShortReason, SaysWhatHappenedInAFewWords) {
  ProbeAttempt a = probed(0, 1, 1, 1);
  a.reason = "probed; planned path of 2 waypoints (direct)";
  EXPECT_EQ(shortReason(a), "direct, 2 waypoints");
  a.reason = "probed; planned path of 7 waypoints (via home)";
  EXPECT_EQ(shortReason(a), "via home, 7 waypoints");
  a.reason = "probed; planned path of 4 waypoints";
  EXPECT_EQ(shortReason(a), "roadmap, 4 waypoints");
  EXPECT_EQ(shortReason(failed(ProbeOutcome::kNoPath,
                               "goal not connected: none of 20 neighbours reachable (4 probing poses tried)")),
            "goal not connected, 4 poses");
  EXPECT_EQ(shortReason(failed(ProbeOutcome::kNoPath,
                               "validator rejected the planned path (3 samples touch obstacle points, 0 in "
                               "self-collision) (2 probing poses tried)")),
            "validator rejected path, ...");
  EXPECT_EQ(shortReason(failed(ProbeOutcome::kUnreachable,
                               "unreachable: no IK solution within the joint limits for any of 36 probe poses")),
            "no IK solution");
  EXPECT_EQ(shortReason(failed(ProbeOutcome::kUnreachable,
                               "in collision: all 5 IK solutions (of 18048, 36 probe "
                               "poses) within the wrist band collide")),
            "every IK solution collides");
  EXPECT_EQ(shortReason(failed(ProbeOutcome::kSkipped, "not needed: the segment was probed from another candidate")),
            "not needed: segment probed");
  const std::string long_reason(80, 'x');
  EXPECT_EQ(shortReason(failed(ProbeOutcome::kExecutionFailed, long_reason)), std::string(25, 'x') + "...");
}

TEST(OutcomeTable, OneScannableRowPerAttemptWithTheFlagAndTheRule) {
  const auto attempts = jobWithOneLongMove();
  const auto table = lines(formatOutcomeTable(attempts));
  ASSERT_EQ(table.size(), 3 + attempts.size()) << formatOutcomeTable(attempts);
  EXPECT_NE(table[0].find("6 rows"), std::string::npos) << table[0];
  EXPECT_NE(table[0].find("1 flagged"), std::string::npos) << table[0];
  EXPECT_NE(table[1].find("> 3 x the median of the probed moves, or > 2 m"), std::string::npos) << table[1];
  for (const std::string& row : table) {
    EXPECT_NE(row.back(), ' ') << "trailing blanks: '" << row << "'";
    if (row.find('!') == std::string::npos) {
      EXPECT_LE(row.size(), 120u) << row;
    }
  }
  // Row 5: the long move, every column.
  std::istringstream row5(table[3 + 4]);
  std::string n, plant, seg, cand, outcome, reason1, reason2, reason3, plan, tool, elbow, pos, ang, bang;
  row5 >> n >> plant >> seg >> cand >> outcome >> reason1 >> reason2 >> reason3 >> plan >> tool >> elbow >> pos >>
      ang >> bang;
  EXPECT_EQ(n, "5");
  EXPECT_EQ(plant, "1");
  EXPECT_EQ(seg, "3");
  EXPECT_EQ(cand, "13");
  EXPECT_EQ(outcome, "probed");
  EXPECT_EQ(reason1 + " " + reason2 + " " + reason3, "roadmap, 3 waypoints");
  EXPECT_EQ(plan, "5.50");
  EXPECT_EQ(tool, "6.40");
  EXPECT_EQ(elbow, "0.50");
  EXPECT_EQ(pos, "1.250");
  EXPECT_EQ(ang, "0.75");
  EXPECT_EQ(bang, "!");
  EXPECT_NE(table[3 + 4].find("! tool 6.40 m > 2.00"), std::string::npos);
  // The unreachable row: no planning, no travel (its 99 m are not a move), no flag.
  std::istringstream row3(table[3 + 2]);
  row3 >> n >> plant >> seg >> cand >> outcome;
  EXPECT_EQ(outcome, "unreachable");
  EXPECT_EQ(table[3 + 2].find("99"), std::string::npos) << table[3 + 2];
  EXPECT_EQ(table[3 + 2].find('!'), std::string::npos);
  size_t flagged = 0;
  for (size_t i = 3; i < table.size(); ++i) flagged += table[i].find("! ") != std::string::npos;
  EXPECT_EQ(flagged, 1u);
}

TEST(OutcomeTable, OutlierLinesNameEachFlaggedRow) {
  const auto out = lines(formatOutliers(jobWithOneLongMove()));
  ASSERT_EQ(out.size(), 2u);
  EXPECT_NE(out[0].find("1 probed moves"), std::string::npos) << out[0];
  EXPECT_NE(out[1].find("row    5"), std::string::npos) << out[1];
  EXPECT_NE(out[1].find("plant 1 segment 3"), std::string::npos) << out[1];
  const auto none = lines(formatOutliers({probed(0, 1.0, 0.5, 1)}));
  ASSERT_EQ(none.size(), 1u);
  EXPECT_NE(none[0].find("none"), std::string::npos);
}

TEST(SegmentProgress, OneLinePerSegmentWithKOfNAndTheTimeLeft) {
  std::vector<ProbeAttempt> rows = {failed(ProbeOutcome::kSkipped, "not needed: x"), probed(3, 0.91, 0.3, 1.24)};
  const std::string p = formatSegmentProgress(10, 40, 1, 3, rows, 8, true, 20.0);
  EXPECT_EQ(p,
            "segment 10/40  plant 1 seg  3  probed      candidate 13 (2 of 8 tried), plan 1.2 ms, tool 0.91 m"
            " | 20 s, ~60 s left");
  const std::string blocked =
      formatSegmentProgress(3, 40, 2, 4,
                            {failed(ProbeOutcome::kNoPath, "no path: x"), failed(ProbeOutcome::kUnreachable, "x"),
                             failed(ProbeOutcome::kNoPath, "no path: y")},
                            5, false, 6.0);
  EXPECT_EQ(blocked,
            "segment  3/40  plant 2 seg  4  blocked     3 of 5 tried: 2 without a collision-free path, 1 without a "
            "collision-free pose | 6 s, ~74 s left");
  const std::string unreachable =
      formatSegmentProgress(40, 40, 2, 4, {failed(ProbeOutcome::kUnreachable, "x")}, 1, false, 80.0);
  EXPECT_NE(unreachable.find("unreachable 1 of 1 tried: none has a collision-free probing pose"), std::string::npos)
      << unreachable;
  EXPECT_NE(unreachable.find("~0 s left"), std::string::npos) << unreachable;
  EXPECT_NE(formatSegmentProgress(1, 2, 0, 0, {}, 0, false, 1.0).find("no candidates"), std::string::npos);
  EXPECT_NE(formatSegmentProgress(1, 2, 0, 0, {}, 4, true, 1.0).find("probed      recorded by an earlier run"),
            std::string::npos);
}

TEST(SegmentationExport, WritesALabelledCloudPclReadsAndTheCsvFiles) {
  const auto dir = std::filesystem::temp_directory_path() / "leaf_probe_segmentation_export_test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  LeafSegmentation s;
  s.cloud.reset(new pcl::PointCloud<pcl::PointXYZ>);
  for (int i = 0; i < 5; ++i) s.cloud->push_back(pcl::PointXYZ(0.1f * i, -0.2f, 0.3f + i));
  s.labels = {0, 0, -1, 3, 3};
  LeafSegmentInfo a, b;
  a.id = 0;
  a.points = 2;
  a.centroid = {0.05, -0.2, 0.35};
  b.id = 3;
  b.points = 2;
  b.centroid = {0.35, -0.2, 3.5};
  s.segments = {a, b};
  ProbeTarget t;
  t.segment = 3;
  t.position = {0.3, -0.2, 3.3};
  t.normal = {0.0, 0.6, 0.8};
  t.rms_m = 0.0002;
  t.supervoxel_points = 42;
  s.candidates = {t, t};
  s.candidates[1].position.x() = 0.4;
  ASSERT_TRUE(writeLeafSegmentations(dir.string(), {{7, &s}}).ok());

  pcl::PCLPointCloud2 blob;
  ASSERT_EQ(pcl::io::loadPCDFile((dir / "plant_7_segments.pcd").string(), blob), 0);
  ASSERT_EQ(blob.width * blob.height, 5u);
  ASSERT_EQ(blob.fields.size(), 4u);
  EXPECT_EQ(blob.fields[3].name, "segment");
  EXPECT_EQ(blob.fields[3].datatype, pcl::PCLPointField::INT32);
  for (int i = 0; i < 5; ++i) {
    float x = 0;
    int32_t label = 0;
    std::memcpy(&x, &blob.data[i * blob.point_step + blob.fields[0].offset], sizeof(x));
    std::memcpy(&label, &blob.data[i * blob.point_step + blob.fields[3].offset], sizeof(label));
    EXPECT_FLOAT_EQ(x, 0.1f * i);
    EXPECT_EQ(label, s.labels[i]);
  }
  std::ifstream segments(dir / "segments.csv"), candidates(dir / "candidates.csv");
  std::stringstream seg_text, cand_text;
  seg_text << segments.rdbuf();
  cand_text << candidates.rdbuf();
  const auto seg_lines = lines(seg_text.str());
  const auto cand_lines = lines(cand_text.str());
  ASSERT_EQ(seg_lines.size(), 3u);
  EXPECT_EQ(seg_lines[0], "plant,segment,points,area_m2,centroid_x_m,centroid_y_m,centroid_z_m");
  EXPECT_EQ(seg_lines[2], "7,3,2,0,0.35,-0.2,3.5");
  ASSERT_EQ(cand_lines.size(), 3u);
  EXPECT_EQ(cand_lines[2], "7,3,1,0.4,-0.2,3.3,0,0.6,0.8,0.0002,42");
  std::filesystem::remove_all(dir);
}

TEST(SegmentationExport, LabelsThatDoNotMatchTheCloudAreAnError) {
  LeafSegmentation s;
  s.cloud.reset(new pcl::PointCloud<pcl::PointXYZ>);
  s.cloud->push_back(pcl::PointXYZ(0, 0, 0));
  auto status = writeSegmentCloud((std::filesystem::temp_directory_path() / "never.pcd").string(), s);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.error().find("0 labels for 1 points"), std::string::npos) << status.error();
}

}  // namespace
}  // namespace leaf_probe

namespace leaf_probe {
namespace {

// summary.json through its real writer: a job whose figures hold NaN and +-Inf (a failed timing, an empty division)
// still writes JSON every parser reads, the non-finite numbers as null.
TEST(JobSummaryJson, NonFiniteNumbersAreNullAndTheFileParses) {
  ProbeJobSummary s;
  s.mapping_s = std::numeric_limits<double>::quiet_NaN();
  s.scanning_s = std::numeric_limits<double>::infinity();
  s.probing_s = 12.5;
  s.leaf_segmentation_ms = {3.0, -std::numeric_limits<double>::infinity(), 4.25};
  s.plants.resize(1);
  s.plants[0].box.id = 7;
  s.plants[0].unobserved_m = std::numeric_limits<double>::quiet_NaN();
  s.plants[0].shadow_points = 321;
  s.plants[0].shadow_seen_by_kinect = 45;
  s.attempts = {probed(1, std::numeric_limits<double>::infinity(), 0.5, 40.0), probed(2, 1.0, 0.5, 60.0)};
  s.warnings = {"scan: plant 7: \"quoted\"\nsecond line"};
  JobAudit audit;
  audit.hardware_seconds = 3.0;
  const std::string path = (std::filesystem::temp_directory_path() / "leaf_probe_summary_nan.json").string();
  ASSERT_TRUE(writeJobSummaryJson(s, audit, path, Json{{"world", {{"jitter_s", std::nan("")}}}}).ok());
  std::ifstream in(path);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::filesystem::remove(path);
  EXPECT_EQ(text.find("nan"), std::string::npos) << text;
  EXPECT_EQ(text.find("inf"), std::string::npos) << text;
  const Json j = Json::parse(text);  // throws on invalid JSON
  EXPECT_TRUE(j["mapping_s"].is_null());
  EXPECT_TRUE(j["scanning_s"].is_null());
  EXPECT_DOUBLE_EQ(j["probing_s"].get<double>(), 12.5);
  ASSERT_EQ(j["leaf_segmentation_ms"].size(), 3u);
  EXPECT_DOUBLE_EQ(j["leaf_segmentation_ms"][0].get<double>(), 3.0);
  EXPECT_TRUE(j["leaf_segmentation_ms"][1].is_null());
  EXPECT_DOUBLE_EQ(j["leaf_segmentation_ms"][2].get<double>(), 4.25);
  EXPECT_TRUE(j["unobserved"][0]["length_m"].is_null());
  EXPECT_EQ(j["unobserved"][0]["plant"].get<int>(), 7);
  EXPECT_EQ(j["unobserved"][0]["shadow_points"].get<int>(), 321);
  EXPECT_EQ(j["unobserved"][0]["shadow_seen_by_kinect"].get<int>(), 45);
  const std::string report = formatJobReport(s, audit, "scene", "probe");
  EXPECT_NE(report.find("321 obstacle points fill space behind its surfaces"), std::string::npos) << report;
  EXPECT_NE(report.find("45 more cells the Kinect saw free"), std::string::npos) << report;
  EXPECT_TRUE(j["travel_m"]["tool"]["max"].is_null());  // the infinite move
  EXPECT_TRUE(j["travel_m"]["tool_total"].is_null());
  EXPECT_EQ(j["outcomes"]["probed"].get<int>(), 2);
  EXPECT_TRUE(j["degraded"].get<bool>());
  EXPECT_EQ(j["warnings"][0].get<std::string>(), s.warnings[0]);
  EXPECT_TRUE(j["world"]["jitter_s"].is_null());
  // The layout the readers of the text have always seen: one line, "key": value.
  EXPECT_NE(text.find("{\"plants\": 1, \"segments\": 0, "), std::string::npos) << text;
  EXPECT_NE(text.find("\"degraded\": true"), std::string::npos) << text;
}

TEST(JsonText, OneLineWithTheOldSeparatorsAndReadableNumbers) {
  const Json j = {{"a", 30.0},
                  {"b", 2e-05},
                  {"c", 0.1 + 0.2},
                  {"d", {1, 2}},
                  {"e", "x\"y"},
                  {"f", nullptr},
                  {"g", std::numeric_limits<double>::infinity()},
                  {"h", Json::object()},
                  {"i", Json::array()}};
  EXPECT_EQ(jsonText(j),
            "{\"a\": 30, \"b\": 2e-05, \"c\": 0.3, \"d\": [1, 2], \"e\": \"x\\\"y\", \"f\": null, \"g\": null, "
            "\"h\": {}, \"i\": []}");
  EXPECT_EQ(jsonText(Json(std::string("\xff"))), "\"\xef\xbf\xbd\"");  // invalid UTF-8 replaced, not thrown
  EXPECT_EQ(Json::parse(jsonText(Json(1234567.891))).get<double>(), 1234567.891);
}

}  // namespace
}  // namespace leaf_probe
