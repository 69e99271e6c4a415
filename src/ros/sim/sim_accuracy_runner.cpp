#include "leaf_probe/ros/sim/sim_accuracy_runner.h"

#include <leaf_probe/SimPlaceBlock.h>
#include <leaf_probe/SimScoreProbe.h>

#include <stdexcept>

namespace leaf_probe {

AccuracyTruth simulatedAccuracyTruth(ros::NodeHandle& nh, const std::string& place_block_service,
                                     const std::string& score_service) {
  AccuracyTruth truth;
  const std::string place = nh.resolveName(place_block_service);
  const std::string score = nh.resolveName(score_service);
  truth.place_block = [place](const AccuracyOrientation& orientation) -> Result<FaceTruth> {
    leaf_probe::SimPlaceBlock srv;
    srv.request.orientation = orientation.name();
    constexpr double kServiceWaitS = 60.0;  // sim_world starts with the simulated hardware
    if (!ros::service::waitForService(place, ros::Duration(kServiceWaitS))) {
      return Error{place + " is not offered (is sim_world running? sim_hardware.launch starts it)"};
    }
    if (!ros::service::call(place, srv)) return Error{place + " did not answer"};
    if (!srv.response.success) return Error{place + ": " + srv.response.message};
    ROS_INFO_STREAM("accuracy_runner: the simulated operator placed the block for " << orientation.name() << ": "
                                                                                    << srv.response.message);
    FaceTruth face;  // the world's truth: it scores the trials and is never given to the routine
    face.centroid_m =
        Eigen::Vector3d(srv.response.face_centroid_m.x, srv.response.face_centroid_m.y, srv.response.face_centroid_m.z);
    face.normal = Eigen::Vector3d(srv.response.face_normal.x, srv.response.face_normal.y, srv.response.face_normal.z);
    return face;
  };
  truth.true_probe = [score](const ros::Time& stamp) -> std::optional<ProbeTruth> {
    leaf_probe::SimScoreProbe srv;
    srv.request.stamp = stamp;
    if (!ros::service::call(score, srv) || !srv.response.tip_known) {
      ROS_WARN_STREAM("accuracy_runner: no true probe pose from " << score << ": " << srv.response.message);
      return std::nullopt;
    }
    ProbeTruth probe;
    probe.tip_m = Eigen::Vector3d(srv.response.true_tip_m.x, srv.response.true_tip_m.y, srv.response.true_tip_m.z);
    probe.axis = Eigen::Vector3d(srv.response.true_axis.x, srv.response.true_axis.y, srv.response.true_axis.z);
    return probe;
  };
  return truth;
}

SimAccuracyRunnerNode::SimAccuracyRunnerNode(ros::NodeHandle& nh, ros::NodeHandle& pnh) {
  const std::string place = pnh.param<std::string>("place_block_service", "/sim_world/place_block");
  const std::string score = pnh.param<std::string>("score_service", "/sim_auditor/score_probe");
  if (place.empty() || score.empty()) {
    throw std::invalid_argument("~place_block_service and ~score_service name the simulation's services (not empty)");
  }
  runner_ = std::make_unique<AccuracyRunnerNode>(nh, pnh, simulatedAccuracyTruth(nh, place, score));
}

}  // namespace leaf_probe
