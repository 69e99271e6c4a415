#include "leaf_probe/fake_ur/fake_ur_script.h"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <map>
#include <set>
#include <sstream>

namespace leaf_probe {
namespace {

const std::set<std::string>& supported() {
  static const std::set<std::string> kFunctions = {"movej",
                                                   "movel",
                                                   "movep",
                                                   "servoj",
                                                   "speedj",
                                                   "stopj",
                                                   "stopl",
                                                   "sleep",
                                                   "sync",
                                                   "textmsg",
                                                   "set_tcp",
                                                   "set_payload",
                                                   "set_digital_out",
                                                   "set_standard_digital_out",
                                                   "set_tool_digital_out"};
  return kFunctions;
}

std::string trim(const std::string& s) {
  size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

/// Splits at commas outside brackets and quotes.
bool splitArguments(const std::string& s, std::vector<std::string>& out) {
  int depth = 0;
  bool quoted = false;
  std::string current;
  for (char c : s) {
    if (c == '"') quoted = !quoted;
    if (!quoted && c == '[') ++depth;
    if (!quoted && c == ']') --depth;
    if (depth < 0) return false;
    if (!quoted && depth == 0 && c == ',') {
      out.push_back(trim(current));
      current.clear();
    } else {
      current += c;
    }
  }
  if (depth != 0 || quoted) return false;
  if (!trim(current).empty() || !out.empty()) out.push_back(trim(current));
  return true;
}

bool parseNumber(const std::string& s, double& out) {
  const std::string t = trim(s);
  if (t.empty()) return false;
  char* end = nullptr;
  out = std::strtod(t.c_str(), &end);
  return end == t.c_str() + t.size() && std::isfinite(out);
}

Result<UrScriptValue> parseValue(const std::string& raw) {
  const std::string s = trim(raw);
  UrScriptValue v;
  if (s.size() >= 2 && s.front() == '"' && s.back() == '"') {
    v.text = s.substr(1, s.size() - 2);
    return v;
  }
  if (s == "True" || s == "False") {
    v.numbers.push_back(s == "True" ? 1.0 : 0.0);
    return v;
  }
  std::string body = s;
  if (!body.empty() && body[0] == 'p') {
    v.is_pose = true;
    body = body.substr(1);
  }
  if (!body.empty() && body.front() == '[') {
    if (body.back() != ']') return Error{"unterminated list '" + s + "'"};
    v.is_list = true;
    std::vector<std::string> items;
    if (!splitArguments(body.substr(1, body.size() - 2), items)) return Error{"malformed list '" + s + "'"};
    for (const auto& item : items) {
      double x = 0.0;
      if (!parseNumber(item, x)) return Error{"'" + item + "' is not a number"};
      v.numbers.push_back(x);
    }
    return v;
  }
  if (v.is_pose) return Error{"'" + s + "' is not a pose"};
  double x = 0.0;
  if (!parseNumber(s, x)) return Error{"'" + s + "' is not a number"};
  v.numbers.push_back(x);
  return v;
}

Status checkArguments(const UrScriptCommand& cmd);

Result<UrScriptCommand> parseStatement(const std::string& line, int line_number) {
  const size_t open = line.find('(');
  if (open == std::string::npos || line.back() != ')') return Error{"expected a function call"};
  UrScriptCommand cmd;
  cmd.line = line_number;
  cmd.function = trim(line.substr(0, open));
  if (!supported().count(cmd.function)) return Error{"unsupported function '" + cmd.function + "'"};
  std::vector<std::string> args;
  if (!splitArguments(line.substr(open + 1, line.size() - open - 2), args)) return Error{"unbalanced brackets"};
  for (const auto& a : args) {
    if (a.empty()) return Error{"empty argument"};
    const size_t eq = a.find('=');
    const bool named = eq != std::string::npos && a.find('[') > eq && a.find('"') > eq;
    auto value = parseValue(named ? a.substr(eq + 1) : a);
    if (!value) return Error{value.error()};
    if (named) {
      const std::string key = trim(a.substr(0, eq));
      if (cmd.named.count(key)) return Error{"argument '" + key + "' given twice"};
      cmd.named[key] = *value;
    } else {
      if (!cmd.named.empty()) return Error{"positional argument after a keyword argument"};
      cmd.positional.push_back(*value);
    }
  }
  // Joint and pose targets have six values.
  const bool needs_target = cmd.function == "movej" || cmd.function == "movel" || cmd.function == "movep" ||
                            cmd.function == "servoj" || cmd.function == "speedj";
  if (cmd.function == "set_tcp") {
    const UrScriptValue* pose = cmd.arg("pose", 0);
    if (!pose || !pose->is_pose || pose->numbers.size() != 6)
      return Error{"set_tcp needs a pose p[x, y, z, rx, ry, rz]"};
  }
  if (needs_target) {
    const UrScriptValue* target = cmd.arg(cmd.function == "speedj" ? "qd" : "q", 0);
    if (!target) target = cmd.arg("pose", 0);
    if (!target || !target->is_list || target->numbers.size() != static_cast<size_t>(kNumJoints)) {
      return Error{cmd.function + " needs a list of 6 numbers"};
    }
  }
  if (auto s = checkArguments(cmd); !s) return Error{s.error()};
  return cmd;
}

/// Range of one argument: a scalar in [min, max] (min_open: > min), or a list of six whose entries are in
/// [min, max]; for set_tcp / pose targets, the translation norm and rotation-vector norm are bounded separately.
struct ArgumentSpec {
  const char* name;
  enum Kind { kScalar, kJoints, kTarget, kTcpPose, kText, kInteger, kBool, kAny } kind;
  double min, max;
  bool min_open = false;
};

constexpr double kMaxJointRad = 4.0 * M_PI;  // the arm checks its own limits after this sanity bound
constexpr double kMaxPoseTranslationM = 5.0;
constexpr double kMaxTcpTranslationM = 1.0;
constexpr double kMaxRotationRad = 2.0 * M_PI + 1e-6;

const std::map<std::string, std::vector<ArgumentSpec>>& argumentSpecs() {
  using A = ArgumentSpec;
  static const std::map<std::string, std::vector<ArgumentSpec>> kSpecs = {
      {"movej",
       {{"q", A::kTarget, -kMaxJointRad, kMaxJointRad},
        {"a", A::kScalar, 0.0, 100.0, true},
        {"v", A::kScalar, 0.0, 10.0, true},
        {"t", A::kScalar, 0.0, 3600.0},
        {"r", A::kScalar, 0.0, 2.0}}},
      {"movel",
       {{"pose", A::kTarget, -kMaxJointRad, kMaxJointRad},
        {"a", A::kScalar, 0.0, 100.0, true},
        {"v", A::kScalar, 0.0, 10.0, true},
        {"t", A::kScalar, 0.0, 3600.0},
        {"r", A::kScalar, 0.0, 2.0}}},
      {"movep",
       {{"pose", A::kTarget, -kMaxJointRad, kMaxJointRad},
        {"a", A::kScalar, 0.0, 100.0, true},
        {"v", A::kScalar, 0.0, 10.0, true},
        {"r", A::kScalar, 0.0, 2.0}}},
      {"servoj",
       {{"q", A::kJoints, -kMaxJointRad, kMaxJointRad},
        {"a", A::kScalar, 0.0, 100.0},
        {"v", A::kScalar, 0.0, 10.0},
        {"t", A::kScalar, 0.002, 10.0},
        {"lookahead_time", A::kScalar, 0.03, 0.2},
        {"gain", A::kScalar, 100.0, 2000.0}}},
      {"speedj",
       {{"qd", A::kJoints, -10.0, 10.0}, {"a", A::kScalar, 0.0, 100.0, true}, {"t", A::kScalar, 0.0, 3600.0}}},
      {"stopj", {{"a", A::kScalar, 0.0, 100.0, true}}},
      {"stopl", {{"a", A::kScalar, 0.0, 100.0, true}}},
      {"sleep", {{"t", A::kScalar, 0.0, 3600.0}}},
      {"sync", {}},
      {"textmsg", {{"s1", A::kAny, 0, 0}, {"s2", A::kAny, 0, 0}}},
      {"set_tcp", {{"pose", A::kTcpPose, 0, 0}}},
      {"set_payload", {{"m", A::kScalar, 0.0, 50.0}, {"cog", A::kJoints, -2.0, 2.0}}},
      {"set_digital_out", {{"n", A::kInteger, 0, 7}, {"b", A::kBool, 0, 1}}},
      {"set_standard_digital_out", {{"n", A::kInteger, 0, 7}, {"b", A::kBool, 0, 1}}},
      {"set_tool_digital_out", {{"n", A::kInteger, 0, 1}, {"b", A::kBool, 0, 1}}},
  };
  return kSpecs;
}

std::string formatNumber(double x) {
  std::ostringstream out;
  out << x;
  return out.str();
}

Status checkArgument(const std::string& function, const ArgumentSpec& spec, const UrScriptValue& v) {
  const std::string what = function + " argument '" + spec.name + "'";
  const auto inRange = [&](double x) { return (spec.min_open ? x > spec.min : x >= spec.min) && x <= spec.max; };
  const std::string range =
      std::string(spec.min_open ? "(" : "[") + formatNumber(spec.min) + ", " + formatNumber(spec.max) + "]";
  switch (spec.kind) {
    case ArgumentSpec::kAny:
      return Status::Ok();
    case ArgumentSpec::kText:
      return v.is_list ? Status(Error{what + " must be a string"}) : Status::Ok();
    case ArgumentSpec::kScalar:
    case ArgumentSpec::kInteger:
    case ArgumentSpec::kBool:
      if (v.is_list || v.numbers.size() != 1) return Error{what + " must be a number"};
      if (!inRange(v.numbers[0])) return Error{what + " = " + formatNumber(v.numbers[0]) + " is outside " + range};
      if (spec.kind != ArgumentSpec::kScalar && v.numbers[0] != std::floor(v.numbers[0])) {
        return Error{what + " must be an integer"};
      }
      return Status::Ok();
    case ArgumentSpec::kJoints:
    case ArgumentSpec::kTarget:
      if (!v.is_list || v.numbers.size() != static_cast<size_t>(kNumJoints)) {
        return Error{function + " needs a list of 6 numbers"};
      }
      if (spec.kind == ArgumentSpec::kTarget && v.is_pose) {
        const Eigen::Vector3d t(v.numbers[0], v.numbers[1], v.numbers[2]);
        const Eigen::Vector3d r(v.numbers[3], v.numbers[4], v.numbers[5]);
        if (t.norm() > kMaxPoseTranslationM) return Error{what + ": pose farther than 5 m from the base"};
        if (r.norm() > kMaxRotationRad) return Error{what + ": rotation vector longer than 2 pi"};
        return Status::Ok();
      }
      for (double x : v.numbers) {
        if (!inRange(x)) return Error{what + ": value " + formatNumber(x) + " is outside " + range};
      }
      return Status::Ok();
    case ArgumentSpec::kTcpPose: {
      if (!v.is_pose || v.numbers.size() != 6) return Error{"set_tcp needs a pose p[x, y, z, rx, ry, rz]"};
      const Eigen::Vector3d t(v.numbers[0], v.numbers[1], v.numbers[2]);
      const Eigen::Vector3d r(v.numbers[3], v.numbers[4], v.numbers[5]);
      if (t.norm() > kMaxTcpTranslationM) return Error{"set_tcp: TCP offset longer than 1 m"};
      if (r.norm() > kMaxRotationRad) return Error{"set_tcp: rotation vector longer than 2 pi"};
      return Status::Ok();
    }
  }
  return Status::Ok();
}

/// Every argument of a supported function: known name or position, no duplicates, value in range.
Status checkArguments(const UrScriptCommand& cmd) {
  const auto& specs = argumentSpecs().at(cmd.function);
  if (cmd.positional.size() > specs.size()) {
    return Error{cmd.function + " takes at most " + std::to_string(specs.size()) + " arguments"};
  }
  for (const auto& [name, value] : cmd.named) {
    size_t index = 0;
    while (index < specs.size() && name != specs[index].name) ++index;
    if (index == specs.size()) return Error{cmd.function + " has no argument '" + name + "'"};
    if (index < cmd.positional.size()) return Error{cmd.function + " argument '" + name + "' given twice"};
  }
  for (size_t i = 0; i < specs.size(); ++i) {
    const UrScriptValue* v = cmd.arg(specs[i].name, i);
    if (v) {
      if (auto s = checkArgument(cmd.function, specs[i], *v); !s) return s;
    }
  }
  return Status::Ok();
}

}  // namespace

const UrScriptValue* UrScriptCommand::arg(const std::string& name, size_t position) const {
  auto it = named.find(name);
  if (it != named.end()) return &it->second;
  return position < positional.size() ? &positional[position] : nullptr;
}

double UrScriptCommand::number(const std::string& name, size_t position, double fallback) const {
  const UrScriptValue* v = arg(name, position);
  return (v && !v->is_list && v->numbers.size() == 1) ? v->numbers[0] : fallback;
}

Result<UrScriptProgram> parseUrScript(const std::string& text) {
  UrScriptProgram program;
  std::istringstream in(text);
  std::string raw;
  int line_number = 0;
  bool in_def = false, ended = false;
  while (std::getline(in, raw)) {
    ++line_number;
    const size_t hash = raw.find('#');
    const std::string line = trim(hash == std::string::npos ? raw : raw.substr(0, hash));
    if (line.empty()) continue;
    const std::string where = "line " + std::to_string(line_number) + ": ";
    if (ended) return Error{where + "text after 'end'"};
    if (line.rfind("def ", 0) == 0) {
      if (in_def || !program.commands.empty()) return Error{where + "nested or late 'def'"};
      const size_t open = line.find('(');
      if (open == std::string::npos || line.substr(line.size() - 3) != "():") {
        return Error{where + "expected 'def name():'"};
      }
      program.name = trim(line.substr(4, open - 4));
      in_def = true;
      continue;
    }
    if (line == "end") {
      if (!in_def) return Error{where + "'end' without 'def'"};
      in_def = false;
      ended = true;
      continue;
    }
    if (!in_def && !program.commands.empty()) return Error{where + "several statements need a 'def ... end' block"};
    auto cmd = parseStatement(line, line_number);
    if (!cmd) return Error{where + cmd.error() + " in '" + line + "'"};
    program.commands.push_back(*cmd);
  }
  if (in_def) return Error{"program '" + program.name + "' lacks 'end'"};
  if (program.commands.empty()) return Error{"empty program"};
  return program;
}

}  // namespace leaf_probe
