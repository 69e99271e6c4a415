#include "leaf_probe/sim/leaf_instrument.h"

#include "leaf_probe/sim/plant_model.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>

namespace leaf_probe {

namespace {

// Leaves of one plant range over this chlorophyll content at their prime (µg/cm^2; healthy C3/C4 leaves 30-60).
constexpr double kMinPrimeChlorophyll = 30.0;
constexpr double kMaxPrimeChlorophyll = 55.0;
// A leaf greens up over its first days and declines slowly after its prime.
constexpr double kGreeningDays = 4.0;
constexpr double kDeclinePerDay = 0.01;
constexpr double kYoungShare = 0.55;  // content of a leaf on its first day, as a share of its prime

// FNV-1a: the same leaf name hashes alike on every platform and in every process (std::hash need not).
uint32_t stableHash(const std::string& text) {
  uint32_t h = 2166136261u;
  for (unsigned char c : text) h = (h ^ c) * 16777619u;
  return h;
}

}  // namespace

double leafAgeDays(const Scene& scene, const std::string& label_name) {
  int plant = -1, leaf = -1;
  if (std::sscanf(label_name.c_str(), "plant%d/leaf%d", &plant, &leaf) != 2 || plant < 0 || leaf < 0) return 0.0;
  int index = 0;
  for (const PotConfig& pot : scene.config.pots) {
    if (!pot.has_plant) continue;
    if (index++ != plant) continue;
    const double age = pot.plant.age_days.value_or(referenceAgeDays(pot.plant.species));
    return std::max(0.0, age - GrowthModel::kPlastochronDays * (leaf + 1));
  }
  return 0.0;
}

LeafInstrument::LeafInstrument(const GroundTruth& truth, unsigned world_seed, LeafInstrumentConfig config)
    : truth_(truth), seed_(world_seed), config_(std::move(config)) {}

double LeafInstrument::chlorophyll(const std::string& label_name, double age_days) const {
  // Deterministic per leaf: the same leaf has the same prime content on every day and in every process.
  std::seed_seq seq{seed_, stableHash(label_name)};
  std::mt19937 rng(seq);
  const double prime = std::uniform_real_distribution<double>(kMinPrimeChlorophyll, kMaxPrimeChlorophyll)(rng);
  const double age = std::max(0.0, age_days);
  const double greening = kYoungShare + (1.0 - kYoungShare) * (1.0 - std::exp(-age / kGreeningDays));
  return prime * greening * std::max(0.5, 1.0 - kDeclinePerDay * std::max(0.0, age - 2.0 * kGreeningDays));
}

double LeafInstrument::reflectance(double wavelength_nm, double chlorophyll_ug_cm2) {
  // Visible: chlorophyll absorbs, a little less in the green. Red edge: a logistic step whose midpoint moves to
  // longer wavelengths with more chlorophyll (the red-edge shift). NIR: the mesophyll plateau.
  const double chl = std::max(1.0, chlorophyll_ug_cm2);
  const double visible = 0.04 + 0.10 * std::exp(-std::pow((wavelength_nm - 550.0) / 30.0, 2.0)) * (35.0 / chl);
  const double edge_nm = 695.0 + 0.45 * chl;
  const double nir = 0.48;
  const double step = 1.0 / (1.0 + std::exp(-(wavelength_nm - edge_nm) / 11.0));
  return visible + (nir - visible) * step;
}

Result<LeafUnderTip> LeafInstrument::leafUnderTip(const Eigen::Vector3d& tip_m, const Eigen::Vector3d& axis,
                                                  double standoff_m) const {
  if (!tip_m.allFinite() || !axis.allFinite()) return Error{"instrument: the tip pose is not finite"};
  const SurfaceQuery q = truth_.closest(tip_m, standoff_m + config_.max_gap_m);
  if (!q.found) {
    return Error{"instrument: no leaf within " + std::to_string((standoff_m + config_.max_gap_m) * 1e3) +
                 " mm of the tip (the probe is on no leaf)"};
  }
  LeafUnderTip leaf;
  leaf.label = q.label;
  leaf.label_name = q.label < truth_.labels().size() ? truth_.labels()[q.label].name : std::to_string(q.label);
  leaf.distance_m = q.distance_m;
  return leaf;
}

Result<InstrumentReading> LeafInstrument::measure(const Eigen::Vector3d& tip_m, const Eigen::Vector3d& axis,
                                                  double standoff_m, double age_days, double stamp_unix_s,
                                                  unsigned noise_seed) const {
  auto leaf = leafUnderTip(tip_m, axis, standoff_m);
  if (!leaf) return Error{leaf.error()};
  const double chl = chlorophyll(leaf->label_name, age_days);
  InstrumentReading m;
  m.instrument = config_.name;
  m.stamp_unix_s = stamp_unix_s;
  m.x_name = "wavelength";
  m.x_unit = "nm";
  m.y_name = "reflectance";
  m.y_unit = "1";
  std::mt19937 rng(noise_seed);
  std::normal_distribution<double> noise(0.0, config_.noise_reflectance);
  for (double w = config_.min_wavelength_nm; w <= config_.max_wavelength_nm + 1e-9; w += config_.step_nm) {
    m.x.push_back(w);
    m.y.push_back(reflectance(w, chl) + noise(rng));
  }
  auto at = [&](double wavelength_nm) {
    // Linear interpolation in the instrument's own samples.
    for (size_t i = 1; i < m.x.size(); ++i) {
      if (m.x[i] >= wavelength_nm) {
        const double f = (wavelength_nm - m.x[i - 1]) / (m.x[i] - m.x[i - 1]);
        return m.y[i - 1] + f * (m.y[i] - m.y[i - 1]);
      }
    }
    return m.y.back();
  };
  m.scalars.push_back({"chlorophyll_index", at(750.0) / at(705.0) - 1.0, "1"});
  m.scalars.push_back({"integration_time", config_.integration_time_ms, "ms"});
  return m;
}

}  // namespace leaf_probe
