#include "leaf_probe/calibration/calibration_files.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "leaf_probe/common/yaml_config.h"

namespace leaf_probe {
namespace {

constexpr double kFarFromCadM = 0.020;
constexpr double kFarFromCadDeg = 5.0;
constexpr double kUnitQuaternionTolerance = 1e-6;

std::string vec(const double* v, int n, int precision = 10) {
  std::ostringstream os;
  os << std::setprecision(precision) << "[";
  for (int i = 0; i < n; ++i) os << (i ? ", " : "") << v[i];
  os << "]";
  return os.str();
}

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) out += (c == '"' || c == '\\') ? std::string("\\") + c : std::string(1, c);
  return out + "\"";
}

Status writeFile(const std::string& path, const std::string& text) {
  std::error_code ec;
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  std::ofstream os(path);
  if (!os) return Error{path + ": cannot write"};
  os << text;
  if (!os) return Error{path + ": write failed"};
  return Status::Ok();
}

}  // namespace

Isometry readXyzQuaternionPose(YamlReader& r) {
  std::vector<double> xyz, q;
  if (!r.has("xyz_m")) r.fail("xyz_m", "is missing");
  if (!r.has("quaternion_xyzw")) r.fail("quaternion_xyzw", "is missing");
  r.read("xyz_m", xyz, 3);
  r.read("quaternion_xyzw", q, 4);
  Isometry T = Isometry::Identity();
  if (xyz.size() != 3 || q.size() != 4) return T;
  for (double v : xyz) {
    if (!std::isfinite(v)) r.fail("xyz_m", "is not finite (NaN pose)");
  }
  const Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
  if (!std::isfinite(quat.norm())) {
    r.fail("quaternion_xyzw", "is not finite (NaN pose)");
    return T;
  }
  if (std::abs(quat.norm() - 1.0) > kUnitQuaternionTolerance) r.fail("quaternion_xyzw", "is not a unit quaternion");
  T.translation() = Eigen::Vector3d(xyz[0], xyz[1], xyz[2]);
  T.linear() = quat.normalized().toRotationMatrix();
  return T;
}

Result<TcpCalibrationFile> loadTcpCalibration(const std::string& path) {
  auto yaml = loadYamlFile(path);
  if (!yaml) return Error{yaml.error()};
  if (!(*yaml)["tcp"]) return Error{path + ": no 'tcp' section"};
  YamlReader r((*yaml)["tcp"], path, "tcp");
  TcpCalibrationFile c;
  std::vector<double> tip, se{0, 0, 0};
  if (!r.has("tip_in_flange_m")) r.fail("tip_in_flange_m", "is missing");
  r.read("tip_in_flange_m", tip, 3);
  r.read("standard_error_mm", se, 3);
  r.read("residual_rms_mm", c.residual_rms_mm, 0.0, 1e3);
  r.read("poses", c.poses, 0, 100000);
  r.read("source", c.source);
  if (tip.size() == 3) c.tip_in_flange_m = Eigen::Vector3d(tip[0], tip[1], tip[2]);
  if (se.size() == 3) c.standard_error_mm = Eigen::Vector3d(se[0], se[1], se[2]);
  if (!c.tip_in_flange_m.allFinite() || c.tip_in_flange_m.norm() > 2.0) {
    r.fail("tip_in_flange_m", "must be finite and within 2 m of the flange");
  }
  if (auto s = r.finish(); !s) return Error{s.error()};
  return c;
}

Result<MountCalibrationFile> loadMountCalibration(const std::string& path, const std::string& section) {
  auto yaml = loadYamlFile(path);
  if (!yaml) return Error{yaml.error()};
  if (!(*yaml)[section]) return Error{path + ": no '" + section + "' section"};
  YamlReader r((*yaml)[section], path, section);
  MountCalibrationFile c;
  if (!(*yaml)[section]["child"]) r.fail("child", "is missing");
  r.read("parent", c.parent);
  r.read("child", c.child);
  c.T_parent_child = readXyzQuaternionPose(r);
  r.read("residual_mm", c.residual_mm, 0.0, 1e6);
  r.read("residual_deg", c.residual_deg, 0.0, 360.0);
  r.read("rms_mm", c.residual_mm, 0.0, 1e6);
  r.read("samples", c.samples, 0, 10000000);
  r.read("lines", c.samples, 0, 10000000);
  r.read("iterations", c.iterations, 0, 100000);
  r.read("planes", c.planes, 0, 100000);
  r.read("points", c.points, 0, 2000000000);
  if (r.has("time_offset_s")) {
    double offset = 0.0;
    r.read("time_offset_s", offset, -1.0, 1.0);
    c.time_offset_s = offset;
  }
  r.read("time_offset_se_s", c.time_offset_se_s, 0.0, 1.0);
  r.read("sweeps", c.sweeps, 0, 100000);
  r.read("method", c.method);
  r.read("source", c.source);
  if (c.parent != "flange") r.fail("parent", "must be 'flange' (DH frame 6)");
  if (c.T_parent_child.translation().norm() > 2.0) r.fail("xyz_m", "must be within 2 m of the flange");
  if (auto s = r.finish(); !s) return Error{s.error()};
  return c;
}

Status writeTcpCalibration(const TcpCalibrationFile& c, const std::string& path) {
  std::ostringstream os;
  os << "# TCP (probe tip) calibration, paper Eq. 3; written by calibrate_tcp.\n"
     << "tcp:\n"
     << "  tip_in_flange_m: " << vec(c.tip_in_flange_m.data(), 3) << "\n"
     << "  standard_error_mm: " << vec(c.standard_error_mm.data(), 3, 4) << "\n"
     << "  residual_rms_mm: " << std::setprecision(4) << c.residual_rms_mm << "\n"
     << "  poses: " << c.poses << "\n"
     << "  source: " << quoted(c.source) << "\n";
  return writeFile(path, os.str());
}

Status writeMountCalibration(const MountCalibrationFile& c, const std::string& section, const std::string& path) {
  const Eigen::Quaterniond q(c.T_parent_child.linear());
  const double xyzw[4] = {q.x(), q.y(), q.z(), q.w()};
  std::ostringstream os;
  const bool profilometer = section == "profilometer";
  os << "# " << (profilometer ? "Profilometer to flange (planar constraints)" : "Kinect hand-eye (Park-Martin)")
     << "; written by " << (profilometer ? "calibrate_profilometer" : "calibrate_handeye") << ".\n"
     << section << ":\n"
     << "  parent: " << c.parent << "\n"
     << "  child: " << c.child << "\n"
     << "  xyz_m: " << vec(c.T_parent_child.translation().data(), 3) << "\n"
     << "  quaternion_xyzw: " << vec(xyzw, 4, 12) << "\n";
  os << std::setprecision(4);
  if (profilometer) {
    os << "  rms_mm: " << c.residual_mm << "\n"
       << "  iterations: " << c.iterations << "\n"
       << "  planes: " << c.planes << "\n"
       << "  lines: " << c.samples << "\n"
       << "  points: " << c.points << "\n";
    if (c.time_offset_s) {
      os << std::setprecision(6) << "  time_offset_s: " << *c.time_offset_s << "\n"
         << "  time_offset_se_s: " << c.time_offset_se_s << "\n"
         << "  sweeps: " << c.sweeps << "\n"
         << std::setprecision(4);
    }
  } else {
    os << "  residual_mm: " << c.residual_mm << "\n"
       << "  residual_deg: " << c.residual_deg << "\n"
       << "  samples: " << c.samples << "\n";
  }
  os << "  method: " << quoted(c.method) << "\n"
     << "  source: " << quoted(c.source) << "\n";
  return writeFile(path, os.str());
}

Result<double> profilometerTimeOffset(const std::string& dir) {
  if (dir == "cad" || dir.empty()) return 0.0;
  auto file = loadMountCalibration(dir + "/" + kProfilometerCalibrationFile, "profilometer");
  if (!file) return Error{"calibration: " + file.error()};
  return file->time_offset_s.value_or(0.0);
}

std::string farFromCadWarning(const std::string& what, const Isometry& result, const Isometry& cad) {
  const double d = (result.translation() - cad.translation()).norm();
  const double a = Eigen::AngleAxisd(result.linear().transpose() * cad.linear()).angle() * 180.0 / M_PI;
  if (d <= kFarFromCadM && a <= kFarFromCadDeg) return "";
  std::ostringstream os;
  os << std::setprecision(3) << what << " is " << d * 1e3 << " mm and " << a << " deg from the CAD guess (more than "
     << kFarFromCadM * 1e3 << " mm or " << kFarFromCadDeg << " deg): check the session";
  return os.str();
}

Result<std::string> urdfWithCalibration(const std::string& urdf_xml, const SensingUnitFrames& frames) {
  Isometry tip = Isometry::Identity();
  tip.translation() = frames.tip_in_flange_m;
  std::string out = urdf_xml;
  for (const auto& [child, T] :
       {std::make_pair(std::string("kinect2_ir_optical_frame"), frames.T_flange_kinect),
        std::make_pair(std::string("profilometer_optical_frame"), frames.T_flange_profilometer),
        std::make_pair(std::string("probe_tip"), tip)}) {
    const size_t at = out.find("<child link=\"" + child + "\"/>");
    if (at == std::string::npos) return Error{"URDF has no joint to '" + child + "'"};
    const size_t begin = out.rfind("<joint", at), end = out.find("</joint>", at);
    if (begin == std::string::npos || end == std::string::npos) return Error{"URDF: malformed joint to " + child};
    const size_t origin = out.find("<origin", begin);
    if (origin == std::string::npos || origin > end) return Error{"URDF: the joint to " + child + " has no origin"};
    const size_t origin_end = out.find("/>", origin);
    const Eigen::Matrix3d& R = T.linear();
    const double pitch = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
    std::ostringstream os;
    os << std::setprecision(12) << "<origin xyz=\"" << T.translation().x() << " " << T.translation().y() << " "
       << T.translation().z() << "\" rpy=\"" << std::atan2(R(2, 1), R(2, 2)) << " " << pitch << " "
       << std::atan2(R(1, 0), R(0, 0)) << "\"/>";
    out.replace(origin, origin_end + 2 - origin, os.str());
  }
  auto check = sensingUnitFromUrdf(out);
  if (!check) return Error{"calibrated URDF: " + check.error()};
  if ((check->T_flange_kinect.matrix() - frames.T_flange_kinect.matrix()).cwiseAbs().maxCoeff() > 1e-9 ||
      (check->T_flange_profilometer.matrix() - frames.T_flange_profilometer.matrix()).cwiseAbs().maxCoeff() > 1e-9 ||
      (check->tip_in_flange_m - frames.tip_in_flange_m).norm() > 1e-9) {
    return Error{"calibrated URDF does not reproduce the calibration (are the sensor joints nested?)"};
  }
  return out;
}

Result<SensingUnitFrames> applyCalibration(const SensingUnitFrames& cad, const std::string& dir,
                                           std::vector<std::string>* used, std::vector<std::string>* warnings) {
  SensingUnitFrames frames = cad;
  const std::string tcp_path = dir + "/" + kTcpCalibrationFile;
  const std::string kinect_path = dir + "/" + kKinectCalibrationFile;
  const std::string profilometer_path = dir + "/" + kProfilometerCalibrationFile;
  auto tcp = loadTcpCalibration(tcp_path);
  if (!tcp) return Error{"calibration: " + tcp.error()};
  auto kinect = loadMountCalibration(kinect_path, "kinect_handeye");
  if (!kinect) return Error{"calibration: " + kinect.error()};
  auto profilometer = loadMountCalibration(profilometer_path, "profilometer");
  if (!profilometer) return Error{"calibration: " + profilometer.error()};
  if (kinect->child != "kinect2_ir_optical_frame") {
    return Error{kinect_path + ": child must be kinect2_ir_optical_frame, got '" + kinect->child + "'"};
  }
  if (profilometer->child != "profilometer_optical_frame") {
    return Error{profilometer_path + ": child must be profilometer_optical_frame, got '" + profilometer->child + "'"};
  }
  frames.tip_in_flange_m = tcp->tip_in_flange_m;
  frames.T_flange_kinect = kinect->T_parent_child;
  frames.T_flange_profilometer = profilometer->T_parent_child;
  if (used) *used = {tcp_path, kinect_path, profilometer_path};
  if (warnings) {
    Isometry tip_cad = Isometry::Identity(), tip_new = Isometry::Identity();
    tip_cad.translation() = cad.tip_in_flange_m;
    tip_new.translation() = frames.tip_in_flange_m;
    for (const std::string& w :
         {farFromCadWarning(tcp_path + ": the probe tip", tip_new, tip_cad),
          farFromCadWarning(kinect_path + ": the Kinect mount", frames.T_flange_kinect, cad.T_flange_kinect),
          farFromCadWarning(profilometer_path + ": the profilometer mount", frames.T_flange_profilometer,
                            cad.T_flange_profilometer)}) {
      if (!w.empty()) warnings->push_back(w);
    }
  }
  return frames;
}

}  // namespace leaf_probe
