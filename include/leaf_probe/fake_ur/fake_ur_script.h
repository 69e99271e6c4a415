// The subset of URScript the fake UR controller understands: a program is either one statement or a
// "def name(): ... end" block of statements; supported statements are movej, movel, movep, servoj, speedj, stopj,
// stopl, sleep, sync, textmsg, set_tcp, and (accepted, without effect) set_payload and the digital output setters,
// with positional or keyword arguments (a=, v=, t=, r=, lookahead_time=, gain=).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/common/types.h"

namespace leaf_probe {

struct UrScriptValue {
  std::vector<double> numbers;  // a scalar holds one number, a list or pose six
  bool is_pose = false;         // written p[...]
  bool is_list = false;
  std::string text;  // string literal (textmsg)
};

struct UrScriptCommand {
  std::string function;                        // e.g. "movej"
  std::vector<UrScriptValue> positional;       // in order
  std::map<std::string, UrScriptValue> named;  // a=..., v=...
  int line = 0;
  /// Argument by name or position (movej(q, a, v, t, r)), or nullptr.
  const UrScriptValue* arg(const std::string& name, size_t position) const;
  /// Scalar argument with a default.
  double number(const std::string& name, size_t position, double fallback) const;
};

struct UrScriptProgram {
  std::string name;  // "" for a single statement
  std::vector<UrScriptCommand> commands;
};

/// Parses one program text. Any malformed or unsupported line makes the whole program an error (as the real
/// controller refuses to compile it), naming the line and what is wrong.
Result<UrScriptProgram> parseUrScript(const std::string& text);

}  // namespace leaf_probe
