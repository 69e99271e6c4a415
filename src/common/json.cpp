#include "leaf_probe/common/json.h"

#include <cmath>
#include <cstdio>
#include <fstream>

namespace leaf_probe {

namespace {

void append(std::string& out, const Json& value) {
  switch (value.type()) {
    case Json::value_t::object: {
      out += '{';
      bool first = true;
      for (const auto& [key, member] : value.items()) {
        if (!first) out += ", ";
        first = false;
        out += Json(key).dump(-1, ' ', false, Json::error_handler_t::replace);
        out += ": ";
        append(out, member);
      }
      out += '}';
      break;
    }
    case Json::value_t::array: {
      out += '[';
      for (size_t i = 0; i < value.size(); ++i) {
        if (i) out += ", ";
        append(out, value[i]);
      }
      out += ']';
      break;
    }
    case Json::value_t::number_float: {
      const double v = value.get<double>();
      if (!std::isfinite(v)) {
        out += "null";
      } else {
        char buffer[32];
        std::snprintf(buffer, sizeof(buffer), "%.15g", v);
        out += buffer;
      }
      break;
    }
    default:  // null, bool, integers, strings, binary: nlohmann's own text
      out += value.dump(-1, ' ', false, Json::error_handler_t::replace);
      break;
  }
}

}  // namespace

std::string jsonText(const Json& value) {
  std::string out;
  append(out, value);
  return out;
}

Status writeJsonFile(const std::string& path, const Json& value) {
  std::ofstream os(path);
  if (!os) return Error{path + ": cannot write"};
  os << jsonText(value) << "\n";
  if (!os) return Error{path + ": write failed"};
  return Status::Ok();
}

Json jsonArray(const Eigen::Vector3d& v) {
  return Json::array({jsonNumber(v.x()), jsonNumber(v.y()), jsonNumber(v.z())});
}

Json jsonNumber(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

}  // namespace leaf_probe
