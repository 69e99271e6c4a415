// The simulated instrument: a leaf reflectance spectrometer whose reading comes from the TRUE leaf under the probe
// tip at the instant of the measurement (the world's tip and arm, never the pipeline's belief), so a test can prove
// that the reading stored for a leaf came from that leaf.
//
// Each leaf (by its ground-truth label) has its own chlorophyll content, drawn from the world seed and the label
// name, which rises while the leaf is young and declines slowly after its prime (age in days). The spectrum is a
// simple leaf model: low visible reflectance with a green bump, the red edge moving to longer wavelengths with more
// chlorophyll, a NIR plateau, plus reflectance noise. The instrument reports the red-edge chlorophyll index
// CI = R(750) / R(705) - 1 (Gitelson et al. 2003) computed from its own noisy spectrum, like a real one.
#pragma once

#include <optional>
#include <string>

#include "leaf_probe/common/result.h"
#include "leaf_probe/probing/instrument_reading.h"
#include "leaf_probe/sim/ground_truth.h"

namespace leaf_probe {

struct LeafInstrumentConfig {
  std::string name = "sim_spectrometer";
  double min_wavelength_nm = 400.0;
  double max_wavelength_nm = 900.0;
  double step_nm = 5.0;
  double noise_reflectance = 0.002;  ///< 1 sigma, per wavelength
  /// The tip must be within the probe's stand-off + this of a true leaf surface along its axis.
  double max_gap_m = 0.01;
  double integration_time_ms = 100.0;
};

/// The leaf under the tip and its truth (for tests and for scoring).
struct LeafUnderTip {
  LabelId label = 0;
  std::string label_name;
  double distance_m = 0.0;        ///< from the tip to the leaf surface
  double chlorophyll_ug_cm2 = 0;  ///< the leaf's true content at this age
};

/// Age in days of the leaf labelled `label_name` ("plantP/leafL") in the scene (on its day): its plant's age less the
/// time its node took to appear (one node per plastochron, bottom up). 0 for a label that is no leaf.
double leafAgeDays(const Scene& scene, const std::string& label_name);

class LeafInstrument {
 public:
  LeafInstrument(const GroundTruth& truth, unsigned world_seed, LeafInstrumentConfig config = {});

  /// The true leaf surface nearest the tip (within standoff + max_gap_m), or why there is none.
  Result<LeafUnderTip> leafUnderTip(const Eigen::Vector3d& tip_m, const Eigen::Vector3d& axis, double standoff_m) const;
  /// A reading with the tip at `tip_m` looking along `axis` (unit), `age_days` the leaf's age; fails clearly when
  /// the tip is on no leaf.
  Result<InstrumentReading> measure(const Eigen::Vector3d& tip_m, const Eigen::Vector3d& axis, double standoff_m,
                                    double age_days, double stamp_unix_s, unsigned noise_seed) const;
  /// The chlorophyll content a leaf (by label name) has at an age, µg/cm^2.
  double chlorophyll(const std::string& label_name, double age_days) const;
  /// Noise-free reflectance of a leaf of this content at a wavelength.
  static double reflectance(double wavelength_nm, double chlorophyll_ug_cm2);

 private:
  const GroundTruth& truth_;
  unsigned seed_;
  LeafInstrumentConfig config_;
};

}  // namespace leaf_probe
