// Strict YAML reading for Config structs: every key must be known, every value in range. Errors name the file,
// the key path and the allowed range, e.g. "config/planner.yaml: planner.cell_size_m = -1 is outside [0.005, 0.5]".
//
// Usage inside a Config loader:
//   YamlReader r(node, "config/planner.yaml", "planner");
//   r.read("cell_size_m", config.cell_size_m, 0.005, 0.5);
//   r.read("seed", config.seed);
//   if (auto status = r.finish(); !status) return Error{status.error()};
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>

#include <array>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "leaf_probe/common/result.h"

namespace leaf_probe {

/// Loads a YAML file; a missing file or a syntax error becomes an Error that names the file.
Result<YAML::Node> loadYamlFile(const std::string& path);

/// `loader` applied to the top-level `section` of the YAML file `file` (e.g. loadSection(sim_yaml, "world",
/// &loadWorldConfig)); the file's errors and the loader's are returned as they are.
template <typename T>
Result<T> loadSection(const std::string& file, const std::string& section,
                      Result<T> (*loader)(const YAML::Node&, const std::string&)) {
  auto yaml = loadYamlFile(file);
  if (!yaml) return Error{yaml.error()};
  return loader((*yaml)[section], file);
}

class YamlReader {
 public:
  /// `node` must be a map (or null: then every key keeps its default). `file` and `prefix` only label errors.
  YamlReader(const YAML::Node& node, std::string file, std::string prefix);

  /// Reads `key` into `out` if present (otherwise `out` keeps its default). Numbers may carry a range.
  void read(const std::string& key, double& out, double min = -1e300, double max = 1e300);
  void read(const std::string& key, int& out, int min = -2147483647, int max = 2147483647);
  void read(const std::string& key, unsigned& out, unsigned min = 0, unsigned max = 4294967295u);
  void read(const std::string& key, bool& out);
  void read(const std::string& key, std::string& out);
  void read(const std::string& key, std::vector<double>& out, size_t expected_size = 0);
  template <size_t N>
  void read(const std::string& key, std::array<double, N>& out) {
    std::vector<double> values(out.begin(), out.end());
    read(key, values, N);
    if (values.size() == N) std::copy(values.begin(), values.end(), out.begin());
  }
  /// Reads a list of 3 finite numbers, e.g. `[0.1, 0.2, 0.3]`, into `out`.
  void read(const std::string& key, Eigen::Vector3d& out);
  /// Reads one of `allowed` values.
  void readEnum(const std::string& key, std::string& out, const std::vector<std::string>& allowed);

  /// Sub-map reader for nested sections; marks the key as used. Errors of the child, including its unknown keys,
  /// are reported by the parent's finish().
  YamlReader child(const std::string& key);
  /// True if `key` is present (marks it as used).
  bool has(const std::string& key);
  /// The raw node of `key` (marks it as used), for lists of maps; null when absent.
  YAML::Node raw(const std::string& key);

  /// Records an error found by the caller (e.g. a cross-field constraint).
  void fail(const std::string& key, const std::string& message);

  /// Reports every error collected and every key that was never read (typo or unknown option).
  Status finish();

  const std::string& file() const { return file_; }
  std::string path(const std::string& key) const { return prefix_.empty() ? key : prefix_ + "." + key; }

 private:
  YAML::Node lookup(const std::string& key);

  struct Shared {
    std::vector<std::string> errors;
    std::vector<YamlReader> children;
  };
  YamlReader(const YAML::Node& node, std::string file, std::string prefix, std::shared_ptr<Shared> shared);
  void collectUnknownKeys(std::vector<std::string>& errors) const;

  YAML::Node node_;
  std::string file_;
  std::string prefix_;
  std::shared_ptr<std::set<std::string>> used_;
  std::shared_ptr<Shared> shared_;
};

}  // namespace leaf_probe
