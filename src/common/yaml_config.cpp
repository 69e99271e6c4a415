#include "leaf_probe/common/yaml_config.h"

#include <cmath>
#include <fstream>

namespace leaf_probe {

Result<YAML::Node> loadYamlFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Error{path + ": cannot open file"};
  try {
    return YAML::Load(in);
  } catch (const YAML::Exception& e) {
    return Error{path + ": YAML syntax error: " + e.what()};
  }
}

YamlReader::YamlReader(const YAML::Node& node, std::string file, std::string prefix)
    : YamlReader(node, std::move(file), std::move(prefix), std::make_shared<Shared>()) {}

YamlReader::YamlReader(const YAML::Node& node, std::string file, std::string prefix, std::shared_ptr<Shared> shared)
    : node_(node),
      file_(std::move(file)),
      prefix_(std::move(prefix)),
      used_(std::make_shared<std::set<std::string>>()),
      shared_(std::move(shared)) {
  if (node_ && !node_.IsNull() && !node_.IsMap()) {
    shared_->errors.push_back(file_ + ": " + (prefix_.empty() ? "<top level>" : prefix_) + " must be a map");
    node_ = YAML::Node();
  }
}

YAML::Node YamlReader::lookup(const std::string& key) {
  used_->insert(key);
  // Undefined (not Null) when absent, and looked up through a const node: yaml-cpp's non-const operator[] would
  // insert the key into the map.
  if (!node_.IsDefined() || !node_.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
  const YAML::Node& map = node_;
  return map[key];
}

void YamlReader::fail(const std::string& key, const std::string& message) {
  shared_->errors.push_back(file_ + ": " + path(key) + ": " + message);
}

namespace {
template <typename T>
bool convert(const YAML::Node& n, T& out) {
  try {
    out = n.as<T>();
    return true;
  } catch (const YAML::Exception&) {
    return false;
  }
}
template <typename T>
std::string str(T v) {
  std::ostringstream os;
  os << v;
  return os.str();
}
}  // namespace

void YamlReader::read(const std::string& key, double& out, double min, double max) {
  YAML::Node n = lookup(key);
  if (!n) return;
  double v = 0.0;
  if (!n.IsScalar() || !convert(n, v) || !std::isfinite(v)) return fail(key, "expected a finite number");
  if (v < min || v > max) return fail(key, str(v) + " is outside [" + str(min) + ", " + str(max) + "]");
  out = v;
}

void YamlReader::read(const std::string& key, int& out, int min, int max) {
  YAML::Node n = lookup(key);
  if (!n) return;
  int v = 0;
  if (!n.IsScalar() || !convert(n, v)) return fail(key, "expected an integer");
  if (v < min || v > max) return fail(key, str(v) + " is outside [" + str(min) + ", " + str(max) + "]");
  out = v;
}

void YamlReader::read(const std::string& key, unsigned& out, unsigned min, unsigned max) {
  YAML::Node n = lookup(key);
  if (!n) return;
  long long v = 0;
  if (!n.IsScalar() || !convert(n, v) || v < 0) return fail(key, "expected a non-negative integer");
  if (v < min || v > max) return fail(key, str(v) + " is outside [" + str(min) + ", " + str(max) + "]");
  out = static_cast<unsigned>(v);
}

void YamlReader::read(const std::string& key, bool& out) {
  YAML::Node n = lookup(key);
  if (!n) return;
  bool v = false;
  if (!n.IsScalar() || !convert(n, v)) return fail(key, "expected true or false");
  out = v;
}

void YamlReader::read(const std::string& key, std::string& out) {
  YAML::Node n = lookup(key);
  if (!n) return;
  if (!n.IsScalar()) return fail(key, "expected a string");
  out = n.Scalar();
}

void YamlReader::read(const std::string& key, std::vector<double>& out, size_t expected_size) {
  YAML::Node n = lookup(key);
  if (!n) return;
  if (!n.IsSequence()) return fail(key, "expected a list of numbers");
  std::vector<double> values;
  for (const auto& item : n) {
    double v = 0.0;
    if (!item.IsScalar() || !convert(item, v) || !std::isfinite(v)) return fail(key, "expected finite numbers");
    values.push_back(v);
  }
  if (expected_size != 0 && values.size() != expected_size) {
    return fail(key, "expected " + str(expected_size) + " numbers, got " + str(values.size()));
  }
  out = std::move(values);
}

void YamlReader::read(const std::string& key, Eigen::Vector3d& out) {
  std::array<double, 3> v{out.x(), out.y(), out.z()};
  read(key, v);
  out = Eigen::Vector3d(v[0], v[1], v[2]);
}

void YamlReader::readEnum(const std::string& key, std::string& out, const std::vector<std::string>& allowed) {
  std::string v = out;
  read(key, v);
  for (const auto& a : allowed) {
    if (a == v) {
      out = v;
      return;
    }
  }
  std::string list;
  for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
  fail(key, "'" + v + "' is not one of {" + list + "}");
}

YamlReader YamlReader::child(const std::string& key) {
  YamlReader c(lookup(key), file_, path(key), shared_);
  shared_->children.push_back(c);
  return c;
}

bool YamlReader::has(const std::string& key) { return static_cast<bool>(lookup(key)); }

YAML::Node YamlReader::raw(const std::string& key) { return lookup(key); }

void YamlReader::collectUnknownKeys(std::vector<std::string>& errors) const {
  if (!node_ || !node_.IsMap()) return;
  for (const auto& kv : node_) {
    const std::string key = kv.first.as<std::string>();
    if (!used_->count(key)) errors.push_back(file_ + ": unknown key '" + path(key) + "'");
  }
}

Status YamlReader::finish() {
  std::vector<std::string> errors = shared_->errors;
  collectUnknownKeys(errors);
  for (const auto& c : shared_->children) c.collectUnknownKeys(errors);
  if (errors.empty()) return Status::Ok();
  std::string all;
  for (const auto& e : errors) all += (all.empty() ? "" : "\n") + e;
  return Error{all};
}

}  // namespace leaf_probe
