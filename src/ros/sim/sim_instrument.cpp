#include "leaf_probe/ros/sim/sim_instrument.h"

#include <stdexcept>

#include "leaf_probe/ros/conversions.h"
#include "leaf_probe/ros/params.h"

namespace leaf_probe {

SimInstrument::SimInstrument(ros::NodeHandle& nh, ros::NodeHandle& pnh) {
  world_ = SimWorld::fromParams(pnh);
  arm_ = std::make_unique<TrueArm>(nh, pnh);
  auto truth = GroundTruth::create(world_->scene);
  if (truth) {
    truth_ = std::move(*truth);
    instrument_ = std::make_unique<LeafInstrument>(*truth_, arm_->world().seed);
  } else {
    // A scene without leaves (the accuracy test's block): the node runs, and every reading fails clearly.
    no_leaves_ = truth.error();
    ROS_WARN_STREAM("sim_instrument: " << no_leaves_ << "; every reading will fail");
  }
  auto standoff = doubleParam(pnh, "standoff_m", standoff_m_, 0.0, 0.1);
  if (!standoff) throw std::runtime_error(standoff.error());
  standoff_m_ = *standoff;
  measure_srv_ = pnh.advertiseService("measure", &SimInstrument::onMeasure, this);
  ROS_INFO_STREAM("sim_instrument: " << nh.resolveName(pnh.getNamespace() + "/measure") << " reads the true leaf under "
                                     << "the true tip (scene '" << world_->scene.config.name << "')");
}

bool SimInstrument::onMeasure(leaf_probe::Measure::Request& /*req*/, leaf_probe::Measure::Response& res) {
  if (!instrument_) {
    res.message = "the simulated scene has no leaf to read (" + no_leaves_ + ")";
    return true;
  }
  // The arm at rest at the probing pose: its latest true state is the instant of the reading.
  const auto flange = arm_->latestFlange();
  if (!flange) {
    res.message = "no true joint state yet";
    return true;
  }
  const WorldConfig& w = arm_->world();
  const Eigen::Vector3d tip = flange->second * w.tip_in_flange_m;
  const Eigen::Vector3d axis = flange->second.linear().col(2);
  auto leaf = instrument_->leafUnderTip(tip, axis, standoff_m_);
  if (!leaf) {
    res.message = leaf.error();
    return true;
  }
  const double age_days = leafAgeDays(world_->scene, leaf->label_name);
  auto reading = instrument_->measure(tip, axis, standoff_m_, age_days, ros::WallTime::now().toSec(),
                                      w.seed * 7919u + readings_++);
  if (!reading) {
    res.message = reading.error();
    return true;
  }
  res.measurement = toRos(*reading);
  res.success = true;
  res.message = "reading of " + leaf->label_name;
  return true;
}

}  // namespace leaf_probe
