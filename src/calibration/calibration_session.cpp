#include "leaf_probe/calibration/calibration_session.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "leaf_probe/common/yaml_config.h"

namespace leaf_probe {
namespace {

namespace fs = std::filesystem;

std::string poseYaml(const Isometry& T) {
  const Eigen::Quaterniond q(T.linear());
  std::ostringstream os;
  os << std::setprecision(10) << "xyz_m: [" << T.translation().x() << ", " << T.translation().y() << ", "
     << T.translation().z() << "], quaternion_xyzw: [" << q.x() << ", " << q.y() << ", " << q.z() << ", " << q.w()
     << "]";
  return os.str();
}

Result<YAML::Node> sessionSection(const std::string& dir, const char* file, const char* section) {
  const std::string path = dir + "/" + file;
  if (!fs::is_directory(dir)) return Error{"session folder " + dir + " does not exist"};
  if (!fs::exists(path)) return Error{"session " + dir + " is missing " + file};
  auto yaml = loadYamlFile(path);
  if (!yaml) return Error{yaml.error()};
  if (!(*yaml)[section]) return Error{path + ": no '" + section + "' section"};
  return (*yaml)[section];
}

/// A stamp to the microsecond whatever its epoch (a robot's clock: 1.8e9 s).
std::string stampText(double stamp_s) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(6) << stamp_s;
  return os.str();
}

Status writeText(const std::string& path, const std::string& text) {
  std::error_code ec;
  fs::create_directories(fs::path(path).parent_path(), ec);
  std::ofstream os(path);
  if (!os) return Error{path + ": cannot write"};
  os << text;
  if (!os) return Error{path + ": write failed"};
  return Status::Ok();
}

/// Rows of a numeric CSV with a fixed header: the first column is the sweep index (< sweeps), then `columns` numbers.
Status readSweepCsv(const std::string& path, const std::string& header, size_t columns, size_t sweeps,
                    const std::function<void(size_t, const std::vector<double>&)>& row_fn) {
  std::ifstream in(path);
  if (!in) return Error{path + ": missing (the session lists sweeps)"};
  std::string row;
  std::getline(in, row);
  if (row != header) return Error{path + ": the header must be " + header};
  std::vector<double> values(columns);
  for (int n = 2; std::getline(in, row); ++n) {
    if (row.empty()) continue;
    std::istringstream is(row);
    long sweep = -1;
    char c = 0;
    is >> sweep;
    bool ok = static_cast<bool>(is) && sweep >= 0 && sweep < static_cast<long>(sweeps);
    for (size_t k = 0; ok && k < columns; ++k) {
      is >> c >> values[k];
      ok = static_cast<bool>(is) && c == ',' && std::isfinite(values[k]);
    }
    if (!ok) {
      return Error{path + ":" + std::to_string(n) + ": malformed row (" + header + ", finite, a sweep of " +
                   std::to_string(sweeps) + ")"};
    }
    row_fn(static_cast<size_t>(sweep), values);
  }
  return Status::Ok();
}

Status readSweepFiles(const std::string& dir, std::vector<CalibrationSweep>& sweeps) {
  auto lines = readSweepCsv(dir + "/" + kProfilometerSweepLinesFile, "sweep,stamp_s,x_m,z_m", 3, sweeps.size(),
                            [&](size_t i, const std::vector<double>& v) {
                              auto& l = sweeps[i].lines;
                              if (l.empty() || l.back().stamp_s != v[0]) l.push_back({v[0], {}});
                              l.back().points.emplace_back(v[1], 0.0, v[2]);
                            });
  if (!lines) return lines;
  auto poses = readSweepCsv(dir + "/" + kProfilometerSweepPosesFile, "sweep,stamp_s,x_m,y_m,z_m,qx,qy,qz,qw", 8,
                            sweeps.size(), [&](size_t i, const std::vector<double>& v) {
                              StampedFlangePose p;
                              p.stamp_s = v[0];
                              p.T_base_flange.translation() = Eigen::Vector3d(v[1], v[2], v[3]);
                              p.T_base_flange.linear() =
                                  Eigen::Quaterniond(v[7], v[4], v[5], v[6]).normalized().toRotationMatrix();
                              sweeps[i].poses.push_back(p);
                            });
  if (!poses) return poses;
  for (auto& sweep : sweeps) {
    std::stable_sort(sweep.poses.begin(), sweep.poses.end(),
                     [](const StampedFlangePose& a, const StampedFlangePose& b) { return a.stamp_s < b.stamp_s; });
  }
  return Status::Ok();
}

}  // namespace

Status writeTcpSession(const std::string& dir, const std::vector<Isometry>& poses) {
  std::ostringstream os;
  os << "# Flange poses (base_link, as reported) with the probe tip on the calibration point.\ntcp_session:\n  "
        "poses:\n";
  for (const Isometry& T : poses) os << "    - {" << poseYaml(T) << "}\n";
  return writeText(dir + "/" + kTcpSessionFile, os.str());
}

Result<std::vector<Isometry>> readTcpSession(const std::string& dir) {
  auto node = sessionSection(dir, kTcpSessionFile, "tcp_session");
  if (!node) return Error{node.error()};
  const std::string path = dir + "/" + kTcpSessionFile;
  YamlReader r(*node, path, "tcp_session");
  const YAML::Node list = r.raw("poses");
  if (!list || !list.IsSequence()) r.fail("poses", "is missing (a list of flange poses)");
  std::vector<Isometry> poses;
  for (size_t i = 0; list && list.IsSequence() && i < list.size(); ++i) {
    YamlReader p(list[i], path, "tcp_session.poses[" + std::to_string(i) + "]");
    poses.push_back(readXyzQuaternionPose(p));
    if (auto s = p.finish(); !s) return Error{s.error()};
  }
  if (auto s = r.finish(); !s) return Error{s.error()};
  return poses;
}

Status writeHandEyeSession(const std::string& dir, const HandEyeSession& s) {
  std::ostringstream os;
  os << std::setprecision(10) << "# Kinect IR images of the chessboard and the flange poses (base_link, as reported).\n"
     << "handeye_session:\n  target: {inner_cols: " << s.target.inner_cols << ", inner_rows: " << s.target.inner_rows
     << ", square_m: " << s.target.square_m << "}\n"
     << "  intrinsics: {width_px: " << s.intrinsics.width_px << ", height_px: " << s.intrinsics.height_px
     << ", fx: " << s.intrinsics.fx << ", fy: " << s.intrinsics.fy << ", cx: " << s.intrinsics.cx
     << ", cy: " << s.intrinsics.cy << "}\n  samples:\n";
  for (size_t i = 0; i < s.images.size(); ++i) {
    os << "    - {image: " << s.images[i] << ", " << poseYaml(s.T_base_flange[i]) << "}\n";
  }
  return writeText(dir + "/" + kHandEyeSessionFile, os.str());
}

Result<HandEyeSession> readHandEyeSession(const std::string& dir) {
  auto node = sessionSection(dir, kHandEyeSessionFile, "handeye_session");
  if (!node) return Error{node.error()};
  const std::string path = dir + "/" + kHandEyeSessionFile;
  YamlReader r(*node, path, "handeye_session");
  HandEyeSession s;
  if (!r.has("target")) r.fail("target", "is missing");
  if (!r.has("intrinsics")) r.fail("intrinsics", "is missing");
  {
    YamlReader t = r.child("target");
    t.read("inner_cols", s.target.inner_cols, 2, 100);
    t.read("inner_rows", s.target.inner_rows, 2, 100);
    t.read("square_m", s.target.square_m, 1e-4, 1.0);
    YamlReader k = r.child("intrinsics");
    for (const char* key : {"width_px", "height_px", "fx", "fy", "cx", "cy"}) {
      if (!(*node)["intrinsics"][key]) k.fail(key, "is missing");
    }
    k.read("width_px", s.intrinsics.width_px, 1, 100000);
    k.read("height_px", s.intrinsics.height_px, 1, 100000);
    k.read("fx", s.intrinsics.fx, 1e-3, 1e6);
    k.read("fy", s.intrinsics.fy, 1e-3, 1e6);
    k.read("cx", s.intrinsics.cx, -1e6, 1e6);
    k.read("cy", s.intrinsics.cy, -1e6, 1e6);
  }
  const YAML::Node list = r.raw("samples");
  if (!list || !list.IsSequence()) r.fail("samples", "is missing (a list of {image, xyz_m, quaternion_xyzw})");
  for (size_t i = 0; list && list.IsSequence() && i < list.size(); ++i) {
    YamlReader p(list[i], path, "handeye_session.samples[" + std::to_string(i) + "]");
    std::string image;
    if (!p.has("image")) p.fail("image", "is missing");
    p.read("image", image);
    s.T_base_flange.push_back(readXyzQuaternionPose(p));
    if (!image.empty() && !fs::exists(dir + "/" + image)) p.fail("image", "names " + image + ", which is missing");
    s.images.push_back(image);
    if (auto st = p.finish(); !st) return Error{st.error()};
  }
  if (auto st = r.finish(); !st) return Error{st.error()};
  return s;
}

Status writeProfilometerSession(const std::string& dir, const ProfilometerSession& s) {
  std::ostringstream yaml, csv;
  yaml << "# Profilometer lines on a flat plate in several poses, with the flange pose of each line (base_link, as\n"
       << "# reported); the points are in " << kProfilometerPointsFile << ".\nprofilometer_session:\n"
       << "  initial: {" << poseYaml(s.initial_T_flange_scanner) << "}\n  lines:\n";
  csv << "line,x_m,z_m\n" << std::setprecision(9);
  int line = 0;
  for (size_t k = 0; k < s.plates.size(); ++k) {
    for (const ProfileSample& l : s.plates[k].lines) {
      yaml << "    - {plate: " << k << ", " << poseYaml(l.T_base_flange) << "}\n";
      for (const auto& p : l.points) csv << line << "," << p.x() << "," << p.z() << "\n";
      ++line;
    }
  }
  if (!s.sweeps.empty()) {
    std::ostringstream lines, poses;
    lines << "sweep,stamp_s,x_m,z_m\n" << std::setprecision(9);
    poses << "sweep,stamp_s,x_m,y_m,z_m,qx,qy,qz,qw\n" << std::setprecision(12);
    yaml << "  sweeps:\n";
    for (size_t i = 0; i < s.sweeps.size(); ++i) {
      const CalibrationSweep& sweep = s.sweeps[i];
      yaml << "    - {plate: " << sweep.plate << "}\n";
      for (const TimedProfileLine& l : sweep.lines) {
        const std::string stamp = stampText(l.stamp_s);
        for (const auto& p : l.points) lines << i << "," << stamp << "," << p.x() << "," << p.z() << "\n";
      }
      for (const StampedFlangePose& p : sweep.poses) {
        const Eigen::Quaterniond q(p.T_base_flange.linear());
        const Eigen::Vector3d t = p.T_base_flange.translation();
        poses << i << "," << stampText(p.stamp_s) << "," << t.x() << "," << t.y() << "," << t.z() << "," << q.x() << ","
              << q.y() << "," << q.z() << "," << q.w() << "\n";
      }
    }
    if (auto st = writeText(dir + "/" + kProfilometerSweepLinesFile, lines.str()); !st) return st;
    if (auto st = writeText(dir + "/" + kProfilometerSweepPosesFile, poses.str()); !st) return st;
  }
  if (auto st = writeText(dir + "/" + kProfilometerSessionFile, yaml.str()); !st) return st;
  return writeText(dir + "/" + kProfilometerPointsFile, csv.str());
}

Result<ProfilometerSession> readProfilometerSession(const std::string& dir) {
  auto node = sessionSection(dir, kProfilometerSessionFile, "profilometer_session");
  if (!node) return Error{node.error()};
  const std::string path = dir + "/" + kProfilometerSessionFile;
  const std::string points_path = dir + "/" + kProfilometerPointsFile;
  if (!fs::exists(points_path)) return Error{"session " + dir + " is missing " + kProfilometerPointsFile};
  YamlReader r(*node, path, "profilometer_session");
  ProfilometerSession s;
  if (!r.has("initial")) r.fail("initial", "is missing (the CAD guess)");
  {
    YamlReader init = r.child("initial");
    s.initial_T_flange_scanner = readXyzQuaternionPose(init);
  }
  const YAML::Node list = r.raw("lines");
  if (!list || !list.IsSequence()) r.fail("lines", "is missing (a list of {plate, xyz_m, quaternion_xyzw})");
  std::vector<std::pair<int, Isometry>> lines;
  for (size_t i = 0; list && list.IsSequence() && i < list.size(); ++i) {
    YamlReader p(list[i], path, "profilometer_session.lines[" + std::to_string(i) + "]");
    int plate = -1;
    if (!p.has("plate")) p.fail("plate", "is missing");
    p.read("plate", plate, 0, 10000);
    lines.emplace_back(plate, readXyzQuaternionPose(p));
    if (auto st = p.finish(); !st) return Error{st.error()};
  }
  const YAML::Node sweeps = r.raw("sweeps");
  for (size_t i = 0; sweeps && sweeps.IsSequence() && i < sweeps.size(); ++i) {
    YamlReader p(sweeps[i], path, "profilometer_session.sweeps[" + std::to_string(i) + "]");
    CalibrationSweep sweep;
    if (!p.has("plate")) p.fail("plate", "is missing");
    p.read("plate", sweep.plate, 0, 10000);
    if (auto st = p.finish(); !st) return Error{st.error()};
    s.sweeps.push_back(std::move(sweep));
  }
  if (sweeps && !sweeps.IsSequence()) r.fail("sweeps", "must be a list of {plate}");
  if (auto st = r.finish(); !st) return Error{st.error()};
  if (!s.sweeps.empty()) {
    if (auto st = readSweepFiles(dir, s.sweeps); !st) return Error{st.error()};
  }
  std::vector<std::vector<Eigen::Vector3d>> points(lines.size());
  std::ifstream in(points_path);
  std::string row;
  std::getline(in, row);
  if (row != "line,x_m,z_m") return Error{points_path + ": the header must be line,x_m,z_m"};
  for (int n = 2; std::getline(in, row); ++n) {
    if (row.empty()) continue;
    std::istringstream is(row);
    long line = -1;
    double x = NAN, z = NAN;
    char c1 = 0, c2 = 0;
    is >> line >> c1 >> x >> c2 >> z;
    if (!is || c1 != ',' || c2 != ',' || line < 0 || line >= static_cast<long>(lines.size())) {
      return Error{points_path + ":" + std::to_string(n) + ": malformed row (line,x_m,z_m with a line of " +
                   std::to_string(lines.size()) + ")"};
    }
    if (!std::isfinite(x) || !std::isfinite(z)) {
      return Error{points_path + ":" + std::to_string(n) + ": non-finite point"};
    }
    points[line].emplace_back(x, 0.0, z);
  }
  for (size_t i = 0; i < lines.size(); ++i) {
    const size_t plate = static_cast<size_t>(lines[i].first);
    if (s.plates.size() <= plate) s.plates.resize(plate + 1);
    s.plates[plate].lines.push_back({lines[i].second, std::move(points[i])});
  }
  return s;
}

Result<TcpSolution> solveTcpSession(const std::string& dir) {
  auto poses = readTcpSession(dir);
  if (!poses) return Error{poses.error()};
  auto result = calibrateTcp(*poses);
  if (!result) return Error{result.error()};
  TcpSolution s;
  s.result = *result;
  s.file.tip_in_flange_m = result->tip_in_flange_m;
  s.file.standard_error_mm = result->tip_in_base_standard_error_m * 1e3;
  s.file.residual_rms_mm = result->residual_rms_m * 1e3;
  s.file.poses = result->num_poses;
  s.file.source = "calibrate_tcp --session " + dir;
  return s;
}

Result<HandEyeSolution> solveHandEyeSession(const std::string& dir) {
  auto session = readHandEyeSession(dir);
  if (!session) return Error{session.error()};
  HandEyeSolution s;
  std::vector<HandEyeSample> samples;
  std::vector<double> reprojection;
  std::vector<std::string> names;
  for (size_t i = 0; i < session->images.size(); ++i) {
    ++s.images;
    const cv::Mat image = cv::imread(dir + "/" + session->images[i], cv::IMREAD_GRAYSCALE);
    if (image.empty()) return Error{dir + "/" + session->images[i] + ": cannot be read as an image"};
    auto det = detectChessboard(image, session->target, session->intrinsics);
    if (!det) {
      s.missed.push_back(session->images[i] + ": " + det.error());
      continue;
    }
    ++s.detected;
    reprojection.push_back(det->reprojection_rms_px);
    names.push_back(session->images[i]);
    samples.push_back({session->T_base_flange[i], det->T_camera_target});
  }
  if (samples.empty())
    return Error{"hand-eye calibration: the target is seen in none of the " + std::to_string(s.images) + " images of " +
                 dir};
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  // Detection quality: a view whose corners fit its own board pose much worse than the others is left out.
  constexpr double kMinReprojectionLimitPx = 0.3, kMinPoseLimitMm = 1.0, kOutlierFactor = 3.0;
  constexpr size_t kMinKept = 3;
  auto drop = [&](const std::vector<double>& score, double limit, const char* what) {
    std::vector<HandEyeSample> kept_samples;
    std::vector<double> kept_reprojection;
    std::vector<std::string> kept_names;
    for (size_t i = 0; i < samples.size(); ++i) {
      if (score[i] > limit) {
        char buf[160];
        std::snprintf(buf, sizeof(buf), ": %s %.3f > %.3f", what, score[i], limit);
        s.rejected.push_back(names[i] + buf);
      } else {
        kept_samples.push_back(samples[i]);
        kept_reprojection.push_back(reprojection[i]);
        kept_names.push_back(names[i]);
      }
    }
    samples = std::move(kept_samples);
    reprojection = std::move(kept_reprojection);
    names = std::move(kept_names);
  };
  if (samples.size() > kMinKept) {
    drop(reprojection, std::max(kOutlierFactor * median(reprojection), kMinReprojectionLimitPx), "reprojection px");
  }
  auto result = calibrateHandEyePark(samples);
  if (!result) return Error{result.error()};
  // Consistency: a view whose target lands far from the others' in base (a wrong detection or a bad flange pose).
  if (samples.size() > kMinKept) {
    const double limit = std::max(kOutlierFactor * median(result->sample_residual_mm), kMinPoseLimitMm);
    const size_t before = samples.size();
    const std::vector<double> residual = result->sample_residual_mm;
    if (std::count_if(residual.begin(), residual.end(), [&](double r) { return r <= limit; }) >=
        static_cast<long>(kMinKept)) {
      drop(residual, limit, "target pose off the others' mm");
    }
    if (samples.size() != before) {
      result = calibrateHandEyePark(samples);
      if (!result) return Error{result.error()};
    }
  }
  double sum_sq = 0.0;
  for (double r : reprojection) sum_sq += r * r;
  s.view_reprojection_px = reprojection;
  s.reprojection_rms_px = std::sqrt(sum_sq / samples.size());
  s.result = *result;
  s.file.child = "kinect2_ir_optical_frame";
  s.file.T_parent_child = result->T_flange_camera;
  s.file.residual_mm = result->residual_mm;
  s.file.residual_deg = result->residual_deg;
  s.file.samples = result->samples;
  s.file.method = "cv::calibrateHandEye PARK";
  s.file.source = "calibrate_handeye --session " + dir;
  return s;
}

Result<ProfilometerSolution> solveProfilometerSession(const std::string& dir) {
  auto session = readProfilometerSession(dir);
  if (!session) return Error{session.error()};
  auto result = calibrateProfilometerPlanar(session->plates, session->initial_T_flange_scanner);
  if (!result) return Error{result.error()};
  ProfilometerSolution s;
  s.result = *result;
  s.file.child = "profilometer_optical_frame";
  s.file.T_parent_child = result->T_flange_scanner;
  s.file.residual_mm = result->iterations.back().rms_m * 1e3;
  s.file.iterations = result->solver_iterations;
  s.file.planes = result->planes;
  s.file.samples = result->lines;
  s.file.points = result->points;
  s.file.method = "planar constraints (Carlson et al. 2015): PCA planes + least squares, SO(3) projection";
  s.file.source = "calibrate_profilometer --session " + dir;
  if (!session->sweeps.empty()) {
    // The start delay with the mount just found (the static lines do not depend on it).
    auto offset = calibrateProfilometerTimeOffset(session->sweeps, result->T_flange_scanner);
    if (!offset) return Error{offset.error() + " (session " + dir + ")"};
    s.time_offset = *offset;
    s.file.time_offset_s = offset->time_offset_s;
    s.file.time_offset_se_s = offset->standard_error_s;
    s.file.sweeps = offset->sweeps;
    s.file.method += "; time offset: moving sweeps on one plane per plate";
    for (const std::string& w : offset->warnings) s.result.warnings.push_back("time offset: " + w);
  }
  return s;
}

}  // namespace leaf_probe
