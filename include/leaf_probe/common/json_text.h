// Text for the JSON files the project writes by hand (summary.json, accuracy.json, cloud sidecars).
#pragma once

#include <string>

namespace leaf_probe {

/// `text` safe inside a JSON string: quotes and backslashes escaped, control characters as spaces (no quotes added).
inline std::string jsonEscaped(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      out += ' ';
    } else {
      out += c;
    }
  }
  return out;
}

}  // namespace leaf_probe
