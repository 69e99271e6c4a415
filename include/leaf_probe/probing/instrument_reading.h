// One instrument reading taken at a probing pose: what the job stores per probe (results folder, study). The ROS
// form is msg/Measurement.msg (srv/Measure.srv asks for it); an instrument that only fires gives a reading with its
// name and no data.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "leaf_probe/common/types.h"

namespace leaf_probe {

struct ReadingScalar {
  std::string name;  ///< e.g. "chlorophyll_index", "Fv/Fm", "integration_time"
  double value = 0.0;
  std::string unit;  ///< e.g. "1", "ms"
};

struct InstrumentReading {
  std::string instrument;
  double stamp_unix_s = 0.0;  ///< when it was taken (UTC seconds since 1970; the hardware's clock in simulation)
  std::string x_name, x_unit;
  std::vector<double> x;
  std::string y_name, y_unit;
  std::vector<double> y;  ///< same length as x
  std::vector<ReadingScalar> scalars;
  std::string raw_file;  ///< the instrument's own file, "" = none

  std::optional<double> scalar(const std::string& name) const {
    for (const ReadingScalar& s : scalars) {
      if (s.name == name) return s.value;
    }
    return std::nullopt;
  }
};

/// What the instrument is told about the reading it is asked for.
struct ReadingRequest {
  std::string probe;
  int plant_id = 0;
  int64_t leaf_id = -1;  ///< the study's stable leaf id; -1 = none
  int segment_id = 0;
  Isometry T_base_tip = Isometry::Identity();  ///< the probe tip as the pipeline believes it, z along the probe axis
  Eigen::Vector3d target_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
};

}  // namespace leaf_probe
