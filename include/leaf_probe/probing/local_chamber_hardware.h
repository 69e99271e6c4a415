// The job's ChamberHardware over devices in this process (the simulated chamber, or any directly driven robot and
// sensors): depth frames become the chamber map with the pipeline's own ChamberMapper (flying-pixel filter,
// back-projection with the calibrated camera mount, self-filter, OctoMap fusion, voxel grid), profilometer lines become
// a cloud with the pipeline's sweep assembly (paper Eq. 1 and 2). The same steps kinect_mapper and sweep_assembler do
// over ROS.
#pragma once

#include <atomic>
#include <vector>

#include "leaf_probe/perception/chamber_mapper.h"
#include "leaf_probe/perception/sweep_assembler.h"
#include "leaf_probe/planning/arm_model.h"
#include "leaf_probe/probing/chamber_devices.h"
#include "leaf_probe/probing/chamber_hardware.h"
#include "leaf_probe/robot/ur_kinematics.h"

namespace leaf_probe {

struct LocalMappingConfig {
  ChamberMapperConfig mapper;
  Isometry T_flange_camera = Isometry::Identity();  ///< the calibrated Kinect mount
};

class LocalChamberHardware : public ChamberHardware {
 public:
  LocalChamberHardware(ChamberDevices& devices, const ArmModel& arm, const LocalMappingConfig& mapping,
                       const SweepAssembler& assembler);

  JointVector joints() const override { return devices_.joints(); }
  Status executePath(const std::vector<JointVector>& path, PathKind kind) override;
  Status newMap() override {
    mapper_.clear();
    return Status::Ok();
  }
  Result<MapView> captureView() override;
  Result<SweepScan> sweep(const SweepMotion& motion, const CropBox& crop) override;
  Result<InstrumentReading> measure(const ProbeSpec& spec, const ReadingRequest& request) override;
  void abort() override { aborted_ = true; }

 private:
  ChamberDevices& devices_;
  const ArmModel& arm_;
  LocalMappingConfig mapping_;
  const SweepAssembler& assembler_;
  UrKinematics kinematics_;
  ChamberMapper mapper_;
  std::atomic<bool> aborted_{false};
};

}  // namespace leaf_probe
