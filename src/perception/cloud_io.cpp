#include "leaf_probe/perception/cloud_io.h"

#include <zlib.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>
#include <vector>

#include "leaf_probe/common/json.h"

namespace leaf_probe {

namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

// Our own readers (PCL's pcl_io drags VTK into every user, and aborts on hostile counts): every count in a header
// is checked against the bytes the file holds before anything is allocated.
constexpr uint64_t kMaxPoints = 500'000'000;
constexpr int kMaxHeaderLines = 1000;

std::string lowerExtension(const std::string& path) {
  const size_t dot = path.find_last_of('.');
  if (dot == std::string::npos) return "";
  std::string ext = path.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

/// Headers are parsed from the file's first bytes only; the data is read once the header's counts have been checked
/// against the file's size, and only as much as they need (a 2 GB sparse file is refused without reading it).
constexpr uint64_t kHeaderBytes = 1 << 20;
/// An ASCII value takes at most this many characters with its separator (a float with 17 digits, sign, exponent).
constexpr uint64_t kMaxAsciiValueBytes = 40;

/// The file's size, and its first `bytes` bytes (all of it when shorter).
struct FileHead {
  std::string data;
  uint64_t size = 0;
};

Result<std::string> readPrefix(const std::string& path, uint64_t bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error{path + ": cannot open file"};
  std::string data(static_cast<size_t>(bytes), '\0');
  in.read(data.data(), static_cast<std::streamsize>(bytes));
  if (in.bad()) return Error{path + ": read error"};
  data.resize(static_cast<size_t>(in.gcount()));
  return data;
}

Result<FileHead> readHead(const std::string& path) {
  std::error_code ec;
  const uint64_t size = std::filesystem::file_size(path, ec);
  if (ec) return Error{path + ": cannot open file (" + ec.message() + ")"};
  auto data = readPrefix(path, std::min(size, kHeaderBytes));
  if (!data) return Error{data.error()};
  return FileHead{std::move(*data), size};
}

/// Reads the first `bytes` of the file into `d` if it holds fewer (the header's part was read already).
Status readUpTo(const std::string& path, uint64_t bytes, std::string& d) {
  if (d.size() >= bytes) return Status::Ok();
  auto all = readPrefix(path, bytes);
  if (!all) return Error{all.error()};
  d = std::move(*all);
  return Status::Ok();
}

/// A header line as an error message quotes it: at most 80 characters (a binary file has no line breaks).
std::string quoteLine(const std::string& line) {
  constexpr size_t kMax = 80;
  std::string out;
  for (char c : line.substr(0, kMax)) out += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
  return "'" + out + (line.size() > kMax ? "...' (" + std::to_string(line.size()) + " characters)" : "'");
}

/// A non-negative decimal integer, nothing else (no sign, no exponent, no trailing characters).
bool parseCount(const std::string& text, uint64_t& value) {
  if (text.empty() || text.size() > 19) return false;
  value = 0;
  for (char c : text) {
    if (c < '0' || c > '9') return false;
    value = value * 10 + static_cast<uint64_t>(c - '0');
  }
  return true;
}

std::vector<std::string> tokens(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> out;
  for (std::string t; in >> t;) out.push_back(t);
  return out;
}

/// Reads header lines from `data` at `pos` (advanced past the line).
bool nextLine(const std::string& data, size_t& pos, std::string& line) {
  if (pos >= data.size()) return false;
  size_t end = data.find('\n', pos);
  if (end == std::string::npos) end = data.size();
  line.assign(data, pos, end - pos);
  if (!line.empty() && line.back() == '\r') line.pop_back();
  pos = end + 1;
  return true;
}

/// Fast whitespace-separated number scanning over the data section of text formats.
class TextScanner {
 public:
  TextScanner(const std::string& data, size_t pos)
      : p_(data.c_str() + std::min(pos, data.size())), end_(data.c_str() + data.size()) {}
  bool number(double& value) {
    while (p_ < end_ && std::isspace(static_cast<unsigned char>(*p_))) ++p_;
    if (p_ >= end_) return false;
    char* stop = nullptr;
    value = std::strtod(p_, &stop);
    if (stop == p_) return false;
    p_ = stop;
    return true;
  }
  /// Skips to the start of the next line.
  void endLine() {
    while (p_ < end_ && *p_ != '\n') ++p_;
    if (p_ < end_) ++p_;
  }
  bool atEnd() {
    while (p_ < end_ && std::isspace(static_cast<unsigned char>(*p_))) ++p_;
    return p_ >= end_;
  }

 private:
  const char* p_;
  const char* end_;
};

enum class ScalarType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kInt64, kUint64, kFloat32, kFloat64 };

size_t scalarSize(ScalarType t) {
  switch (t) {
    case ScalarType::kInt8:
    case ScalarType::kUint8:
      return 1;
    case ScalarType::kInt16:
    case ScalarType::kUint16:
      return 2;
    case ScalarType::kInt32:
    case ScalarType::kUint32:
    case ScalarType::kFloat32:
      return 4;
    default:
      return 8;
  }
}

double readScalar(const unsigned char* p, ScalarType t, bool swap) {
  unsigned char b[8];
  const size_t n = scalarSize(t);
  for (size_t i = 0; i < n; ++i) b[i] = swap ? p[n - 1 - i] : p[i];
  switch (t) {
    case ScalarType::kInt8:
      return static_cast<int8_t>(b[0]);
    case ScalarType::kUint8:
      return b[0];
    case ScalarType::kInt16: {
      int16_t v;
      std::memcpy(&v, b, 2);
      return v;
    }
    case ScalarType::kUint16: {
      uint16_t v;
      std::memcpy(&v, b, 2);
      return v;
    }
    case ScalarType::kInt32: {
      int32_t v;
      std::memcpy(&v, b, 4);
      return v;
    }
    case ScalarType::kUint32: {
      uint32_t v;
      std::memcpy(&v, b, 4);
      return v;
    }
    case ScalarType::kInt64: {
      int64_t v;
      std::memcpy(&v, b, 8);
      return static_cast<double>(v);
    }
    case ScalarType::kUint64: {
      uint64_t v;
      std::memcpy(&v, b, 8);
      return static_cast<double>(v);
    }
    case ScalarType::kFloat32: {
      float v;
      std::memcpy(&v, b, 4);
      return v;
    }
    case ScalarType::kFloat64: {
      double v;
      std::memcpy(&v, b, 8);
      return v;
    }
  }
  return 0.0;
}

Result<Cloud::Ptr> makeCloud(uint64_t points) {
  auto cloud = std::make_shared<Cloud>();
  cloud->resize(static_cast<size_t>(points));
  cloud->width = static_cast<uint32_t>(points);
  cloud->height = 1;
  return cloud;
}

// ------------------------------------------------------------------------------------------------- XYZ text

Result<Cloud::Ptr> loadXyzText(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Error{path + ": cannot open file"};
  auto cloud = std::make_shared<Cloud>();
  std::string line;
  size_t line_number = 0;
  // Lines are read at most kMaxXyzLine characters long: a binary file (no line breaks) is refused at its first
  // line instead of being read whole as one.
  constexpr std::streamsize kMaxXyzLine = 4096;
  std::vector<char> buffer(kMaxXyzLine + 1);
  while (in.getline(buffer.data(), kMaxXyzLine + 1) || in.gcount() > 0) {
    ++line_number;
    if (in.fail() && !in.eof()) {
      return Error{path + ":" + std::to_string(line_number) + ": a line longer than " + std::to_string(kMaxXyzLine) +
                   " characters: not an XYZ text file (x y z in metres per line)"};
    }
    line.assign(buffer.data());
    const size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    const char* p = line.c_str();
    double xyz[3];
    for (double& v : xyz) {
      char* stop = nullptr;
      v = std::strtod(p, &stop);
      if (stop == p) {
        return Error{path + ":" + std::to_string(line_number) + ": expected at least three numbers (x y z in metres)"};
      }
      p = stop;
    }
    if (cloud->size() >= kMaxPoints) return Error{path + ": more than " + std::to_string(kMaxPoints) + " points"};
    cloud->push_back(pcl::PointXYZ(static_cast<float>(xyz[0]), static_cast<float>(xyz[1]), static_cast<float>(xyz[2])));
  }
  if (in.bad()) return Error{path + ": read error"};
  cloud->width = static_cast<uint32_t>(cloud->size());
  cloud->height = 1;
  return cloud;
}

// ------------------------------------------------------------------------------------------------------ PCD

// LZF decompression (the format of PCD binary_compressed); false on corrupt input.
bool lzfDecompress(const unsigned char* in, size_t in_size, unsigned char* out, size_t out_size) {
  size_t ip = 0, op = 0;
  while (ip < in_size) {
    const unsigned ctrl = in[ip++];
    if (ctrl < 32) {  // literal run of ctrl + 1 bytes
      const size_t len = ctrl + 1;
      if (ip + len > in_size || op + len > out_size) return false;
      std::memcpy(out + op, in + ip, len);
      ip += len;
      op += len;
    } else {  // back reference
      size_t len = ctrl >> 5;
      if (len == 7) {
        if (ip >= in_size) return false;
        len += in[ip++];
      }
      len += 2;
      if (ip >= in_size) return false;
      const size_t back = ((ctrl & 0x1f) << 8) + in[ip++] + 1;
      if (back > op || op + len > out_size) return false;
      for (size_t i = 0; i < len; ++i, ++op) out[op] = out[op - back];
    }
  }
  return op == out_size;
}

struct PcdField {
  std::string name;
  ScalarType type = ScalarType::kFloat32;
  uint64_t count = 1;
  size_t offset = 0;  ///< bytes from the start of a point record
};

Error notPcd(const std::string& path, const std::string& why) { return Error{path + ": not a valid PCD file: " + why}; }

Error pcdTooMany(const std::string& path, uint64_t points, uint64_t at_most) {
  return notPcd(path, "the header says " + std::to_string(points) + " points but the data holds at most " +
                          std::to_string(at_most));
}

/// A PCD header's lines as given, and where the data starts.
struct PcdHeader {
  std::vector<std::string> names, sizes, types, counts;
  uint64_t width = 0, height = 1, points = 0;
  std::string format;
  size_t data_pos = 0;
};

// Parses the header in `d` up to its DATA line and checks its counts against each other.
Result<PcdHeader> readPcdHeader(const std::string& d, const std::string& path) {
  auto bad = [&](const std::string& why) { return notPcd(path, why); };
  PcdHeader h;
  bool have_width = false, have_points = false, have_version = false;
  size_t pos = 0;
  std::string line;
  for (int n = 0; h.format.empty(); ++n) {
    if (n >= kMaxHeaderLines || !nextLine(d, pos, line)) return bad("header without a DATA line");
    std::vector<std::string> t = tokens(line);
    if (t.empty() || t[0][0] == '#') continue;
    const std::string key = t[0];
    t.erase(t.begin());
    if (key == "VERSION") {
      have_version = true;
    } else if (key == "FIELDS") {
      h.names = t;
    } else if (key == "SIZE") {
      h.sizes = t;
    } else if (key == "TYPE") {
      h.types = t;
    } else if (key == "COUNT") {
      h.counts = t;
    } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
      uint64_t v = 0;
      if (t.size() != 1 || !parseCount(t[0], v))
        return bad(key + " must be one non-negative integer, not " + quoteLine(line));
      (key == "WIDTH" ? h.width : key == "HEIGHT" ? h.height : h.points) = v;
      have_width |= key == "WIDTH";
      have_points |= key == "POINTS";
    } else if (key == "VIEWPOINT") {
      continue;
    } else if (key == "DATA") {
      if (t.size() != 1) return bad("DATA needs one of ascii, binary, binary_compressed");
      h.format = t[0];
    } else {
      return bad("unknown header line " + quoteLine(line));
    }
  }
  h.data_pos = pos;
  if (!have_version && h.names.empty()) return bad("header not recognised");
  if (h.names.empty()) return bad("no FIELDS line");
  if (h.counts.empty()) h.counts.assign(h.names.size(), "1");
  if (h.sizes.size() != h.names.size() || h.types.size() != h.names.size() || h.counts.size() != h.names.size()) {
    return bad("FIELDS, SIZE, TYPE and COUNT must list the same number of entries");
  }
  if (!have_width) return bad("no WIDTH line");
  if (h.width > kMaxPoints || h.height > kMaxPoints || h.width * h.height > kMaxPoints) {
    return bad("WIDTH x HEIGHT too large");
  }
  if (!have_points) h.points = h.width * h.height;
  if (h.points != h.width * h.height) {
    return bad("POINTS " + std::to_string(h.points) +
               " differs from WIDTH x HEIGHT = " + std::to_string(h.width * h.height));
  }
  return h;
}

/// A PCD point record: its fields, its size in bytes, which fields are x, y and z, and how many values it holds.
struct PcdLayout {
  std::vector<PcdField> fields;
  size_t stride = 0;
  int xyz[3] = {-1, -1, -1};
  uint64_t values = 0;
};

// The point record the header's FIELDS, SIZE, TYPE and COUNT describe; it must hold x, y and z.
Result<PcdLayout> pcdLayout(const PcdHeader& h, const std::string& path) {
  PcdLayout l;
  l.fields.resize(h.names.size());
  for (size_t i = 0; i < h.names.size(); ++i) {
    PcdField& f = l.fields[i];
    f.name = h.names[i];
    uint64_t size = 0;
    if (!parseCount(h.sizes[i], size) || !parseCount(h.counts[i], f.count) || f.count == 0 || f.count > 100000 ||
        h.types[i].size() != 1) {
      return notPcd(path, "field '" + f.name + "' has a bad SIZE, TYPE or COUNT");
    }
    const char type = h.types[i][0];
    if (type == 'F' && size == 4)
      f.type = ScalarType::kFloat32;
    else if (type == 'F' && size == 8)
      f.type = ScalarType::kFloat64;
    else if (type == 'I' && size == 1)
      f.type = ScalarType::kInt8;
    else if (type == 'I' && size == 2)
      f.type = ScalarType::kInt16;
    else if (type == 'I' && size == 4)
      f.type = ScalarType::kInt32;
    else if (type == 'I' && size == 8)
      f.type = ScalarType::kInt64;
    else if (type == 'U' && size == 1)
      f.type = ScalarType::kUint8;
    else if (type == 'U' && size == 2)
      f.type = ScalarType::kUint16;
    else if (type == 'U' && size == 4)
      f.type = ScalarType::kUint32;
    else if (type == 'U' && size == 8)
      f.type = ScalarType::kUint64;
    else
      return notPcd(path, "field '" + f.name + "' has an unsupported TYPE " + h.types[i] + " / SIZE " + h.sizes[i]);
    f.offset = l.stride;
    l.stride += static_cast<size_t>(size * f.count);
    for (int a = 0; a < 3; ++a) {
      if (f.name == std::string(1, static_cast<char>('x' + a))) l.xyz[a] = static_cast<int>(i);
    }
  }
  if (l.xyz[0] < 0 || l.xyz[1] < 0 || l.xyz[2] < 0) return Error{path + ": the pcd file has no x/y/z fields"};
  for (const auto& f : l.fields) l.values += f.count;
  return l;
}

// The header's counts against the file's size (`available` bytes after the header): the data bytes to read.
Result<uint64_t> pcdDataBytes(const std::string& path, const PcdHeader& h, const PcdLayout& l, uint64_t available,
                              std::string& d) {
  const size_t pos = h.data_pos;
  uint64_t need = available;
  if (h.format == "ascii") {
    need = std::min(available, h.points * l.values * kMaxAsciiValueBytes + 2);
  } else if (h.format == "binary") {
    if (l.stride == 0 || h.points > available / l.stride) {
      return pcdTooMany(path, h.points, l.stride ? available / l.stride : 0);
    }
    need = h.points * l.stride;
  } else if (h.format == "binary_compressed" && available >= 8) {
    if (auto status = readUpTo(path, pos + 8, d); !status) return Error{status.error()};
    uint32_t compressed = 0;
    std::memcpy(&compressed, d.data() + pos, 4);
    need = std::min<uint64_t>(available, 8ull + compressed);
  }
  return need;
}

// DATA ascii: the values of each point in field order; x, y and z are the first value of their fields.
Result<Cloud::Ptr> pcdAscii(const std::string& path, const std::string& d, size_t pos, size_t remaining,
                            uint64_t points, const PcdLayout& l) {
  // Each point needs at least one character and a separator per value.
  if (points > remaining / (2 * l.values) + 1) return pcdTooMany(path, points, remaining / (2 * l.values) + 1);
  Cloud::Ptr cloud = *makeCloud(points);
  TextScanner scan(d, pos);
  for (uint64_t p = 0; p < points; ++p) {
    float out[3] = {0, 0, 0};
    for (size_t i = 0; i < l.fields.size(); ++i) {
      for (uint64_t c = 0; c < l.fields[i].count; ++c) {
        double v = 0.0;
        if (!scan.number(v))
          return notPcd(path, "point " + std::to_string(p) + " of " + std::to_string(points) +
                                  " is missing or not a number (truncated file?)");
        for (int a = 0; a < 3; ++a) {
          if (static_cast<int>(i) == l.xyz[a] && c == 0) out[a] = static_cast<float>(v);
        }
      }
    }
    (*cloud)[p] = pcl::PointXYZ(out[0], out[1], out[2]);
  }
  return cloud;
}

// DATA binary: one record of `stride` bytes per point, little-endian.
Result<Cloud::Ptr> pcdBinary(const std::string& path, const std::string& d, size_t pos, size_t remaining,
                             uint64_t points, const PcdLayout& l) {
  const size_t stride = l.stride;
  if (stride == 0 || points > remaining / stride) return pcdTooMany(path, points, stride ? remaining / stride : 0);
  Cloud::Ptr cloud = *makeCloud(points);
  const PcdField& fx = l.fields[l.xyz[0]];
  const PcdField& fy = l.fields[l.xyz[1]];
  const PcdField& fz = l.fields[l.xyz[2]];
  const auto* base = reinterpret_cast<const unsigned char*>(d.data() + pos);
  for (uint64_t p = 0; p < points; ++p) {
    const unsigned char* rec = base + p * stride;
    (*cloud)[p] = pcl::PointXYZ(static_cast<float>(readScalar(rec + fx.offset, fx.type, false)),
                                static_cast<float>(readScalar(rec + fy.offset, fy.type, false)),
                                static_cast<float>(readScalar(rec + fz.offset, fz.type, false)));
  }
  return cloud;
}

// DATA binary_compressed: the compressed and uncompressed sizes, then LZF data holding the fields column by column.
Result<Cloud::Ptr> pcdCompressed(const std::string& path, const std::string& d, size_t pos, size_t remaining,
                                 uint64_t points, const PcdLayout& l) {
  auto bad = [&](const std::string& why) { return notPcd(path, why); };
  if (remaining < 8) return bad("binary_compressed data without its sizes");
  uint32_t compressed = 0, uncompressed = 0;
  std::memcpy(&compressed, d.data() + pos, 4);
  std::memcpy(&uncompressed, d.data() + pos + 4, 4);
  if (compressed > remaining - 8) return bad("compressed size " + std::to_string(compressed) + " exceeds the file");
  if (static_cast<uint64_t>(uncompressed) != points * l.stride) {
    return bad("uncompressed size " + std::to_string(uncompressed) + " is not POINTS x point size " +
               std::to_string(points * l.stride));
  }
  // LZF expands at most ~ 1 + 1/32 per input byte ... and compresses at most 256:1 (back references).
  if (static_cast<uint64_t>(uncompressed) > 300ull * compressed + 64) return bad("implausible compression ratio");
  std::vector<unsigned char> raw(uncompressed);
  if (!lzfDecompress(reinterpret_cast<const unsigned char*>(d.data() + pos + 8), compressed, raw.data(), raw.size())) {
    return bad("corrupt compressed data");
  }
  Cloud::Ptr cloud = *makeCloud(points);
  // Column-major: all values of field 0, then of field 1, ...
  for (int a = 0; a < 3; ++a) {
    const PcdField& f = l.fields[l.xyz[a]];
    const size_t size = scalarSize(f.type);
    const unsigned char* column = raw.data() + f.offset * points;
    for (uint64_t p = 0; p < points; ++p) {
      (*cloud)[p].data[a] = static_cast<float>(readScalar(column + p * size * f.count, f.type, false));
    }
  }
  return cloud;
}

// The points of the data after the header (`d` holds the file's bytes read so far), by the header's DATA format.
Result<Cloud::Ptr> decodePcdData(const std::string& path, const PcdHeader& h, const PcdLayout& l,
                                 const std::string& d) {
  const size_t pos = h.data_pos;
  const size_t remaining = pos <= d.size() ? d.size() - pos : 0;
  if (h.format == "ascii") return pcdAscii(path, d, pos, remaining, h.points, l);
  if (h.format == "binary") return pcdBinary(path, d, pos, remaining, h.points, l);
  if (h.format == "binary_compressed") return pcdCompressed(path, d, pos, remaining, h.points, l);
  return notPcd(path, "unknown DATA format '" + h.format + "'");
}

Result<Cloud::Ptr> loadPcd(const std::string& path) {
  auto head = readHead(path);
  if (!head) return Error{head.error()};
  std::string d = std::move(head->data);
  const auto header = readPcdHeader(d, path);
  if (!header) return header.failure();
  const PcdHeader& h = *header;
  const auto layout = pcdLayout(h, path);
  if (!layout) return layout.failure();
  // The header's counts against the file's size, then only the bytes they need.
  const uint64_t available = head->size > h.data_pos ? head->size - h.data_pos : 0;
  const auto need = pcdDataBytes(path, h, *layout, available, d);
  if (!need) return need.failure();
  if (auto status = readUpTo(path, h.data_pos + *need, d); !status) return Error{status.error()};
  auto cloud = decodePcdData(path, h, *layout, d);
  if (!cloud) return cloud;
  if (h.height > 1 && (*cloud)->size() == h.width * h.height) {
    (*cloud)->width = static_cast<uint32_t>(h.width);
    (*cloud)->height = static_cast<uint32_t>(h.height);
  }
  return cloud;
}

// ------------------------------------------------------------------------------------------------------ PLY

struct PlyProperty {
  std::string name;
  ScalarType type = ScalarType::kFloat32;
  bool list = false;
  ScalarType count_type = ScalarType::kUint8;
};

struct PlyElement {
  std::string name;
  uint64_t count = 0;
  std::vector<PlyProperty> properties;
};

bool plyType(const std::string& name, ScalarType& type) {
  static const std::pair<const char*, ScalarType> kTypes[] = {
      {"char", ScalarType::kInt8},      {"int8", ScalarType::kInt8},       {"uchar", ScalarType::kUint8},
      {"uint8", ScalarType::kUint8},    {"short", ScalarType::kInt16},     {"int16", ScalarType::kInt16},
      {"ushort", ScalarType::kUint16},  {"uint16", ScalarType::kUint16},   {"int", ScalarType::kInt32},
      {"int32", ScalarType::kInt32},    {"uint", ScalarType::kUint32},     {"uint32", ScalarType::kUint32},
      {"float", ScalarType::kFloat32},  {"float32", ScalarType::kFloat32}, {"double", ScalarType::kFloat64},
      {"float64", ScalarType::kFloat64}};
  for (const auto& [n, t] : kTypes) {
    if (name == n) {
      type = t;
      return true;
    }
  }
  return false;
}

Error notPly(const std::string& path, const std::string& why) { return Error{path + ": not a valid PLY file: " + why}; }

/// A PLY header: its format, its elements in file order, and where the data starts.
struct PlyHeader {
  std::string format;
  std::vector<PlyElement> elements;
  size_t data_pos = 0;
};

// Parses the header in `d` from its 'ply' line to end_header.
Result<PlyHeader> readPlyHeader(const std::string& d, const std::string& path) {
  auto bad = [&](const std::string& why) { return notPly(path, why); };
  PlyHeader h;
  size_t pos = 0;
  std::string line;
  if (!nextLine(d, pos, line) || line != "ply") return bad("header not recognised (no 'ply' line)");
  for (int n = 0;; ++n) {
    if (n >= kMaxHeaderLines || !nextLine(d, pos, line)) return bad("header without end_header");
    const std::vector<std::string> t = tokens(line);
    if (t.empty()) continue;
    if (t[0] == "end_header") break;
    if (t[0] == "comment" || t[0] == "obj_info") continue;
    if (t[0] == "format") {
      if (t.size() != 3 || (t[1] != "ascii" && t[1] != "binary_little_endian" && t[1] != "binary_big_endian")) {
        return bad("unsupported format line " + quoteLine(line));
      }
      h.format = t[1];
    } else if (t[0] == "element") {
      PlyElement e;
      if (t.size() != 3 || !parseCount(t[2], e.count)) {
        return bad(quoteLine(line) + ": an element needs a name and a non-negative integer count");
      }
      if (e.count > kMaxPoints) return bad(quoteLine(line) + ": more than " + std::to_string(kMaxPoints) + " entries");
      e.name = t[1];
      h.elements.push_back(e);
    } else if (t[0] == "property") {
      if (h.elements.empty()) return bad("property before any element");
      PlyProperty p;
      bool ok = false;
      if (t.size() == 5 && t[1] == "list") {
        p.list = true;
        ok = plyType(t[2], p.count_type) && plyType(t[3], p.type);
        p.name = t[4];
      } else if (t.size() == 3) {
        ok = plyType(t[1], p.type);
        p.name = t[2];
      }
      if (!ok) return bad("unsupported property line " + quoteLine(line));
      h.elements.back().properties.push_back(p);
    } else {
      return bad("unknown header line " + quoteLine(line));
    }
  }
  h.data_pos = pos;
  if (h.format.empty()) return bad("no format line");
  return h;
}

/// The vertex element (the last of that name) and which of its properties are x, y and z.
struct PlyVertex {
  const PlyElement* element = nullptr;
  int xyz[3] = {-1, -1, -1};
};

Result<PlyVertex> plyVertex(const PlyHeader& h, const std::string& path) {
  PlyVertex v;
  for (const auto& e : h.elements) {
    if (e.name == "vertex") v.element = &e;
  }
  if (!v.element) return notPly(path, "no vertex element");
  const std::vector<PlyProperty>& properties = v.element->properties;
  for (size_t i = 0; i < properties.size(); ++i) {
    for (int a = 0; a < 3; ++a) {
      if (!properties[i].list && properties[i].name == std::string(1, static_cast<char>('x' + a))) {
        v.xyz[a] = static_cast<int>(i);
      }
    }
  }
  if (v.xyz[0] < 0 || v.xyz[1] < 0 || v.xyz[2] < 0) return Error{path + ": the ply file has no x/y/z fields"};
  return v;
}

// The bytes the elements up to the vertices can take, from the header, when no list comes before them (lists
// have their lengths in the data): only those are read, at most the file's size (`available` bytes after the
// header); the counts are then checked against what was read.
uint64_t plyDataBytes(const PlyHeader& h, const PlyElement* vertex, uint64_t available) {
  uint64_t need = 0;
  bool bounded = true;
  for (const auto& e : h.elements) {
    uint64_t entry = 0;
    for (const auto& p : e.properties) {
      if (p.list) bounded = false;
      entry += h.format == "ascii" ? kMaxAsciiValueBytes : scalarSize(p.type);
    }
    need += e.count * (entry + (h.format == "ascii" ? 2 : 0));
    if (&e == vertex || !bounded) break;
  }
  return bounded ? std::min(available, need) : available;
}

Error plyTooMany(const std::string& path, const PlyElement& vertex, uint64_t at_most) {
  return notPly(path, "the header says " + std::to_string(vertex.count) + " vertices but the data holds at most " +
                          std::to_string(at_most));
}

// ASCII data: one line per entry; the elements before the vertices are skipped line by line.
Result<Cloud::Ptr> plyAscii(const std::string& path, const PlyHeader& h, const PlyVertex& v, const std::string& d,
                            size_t remaining) {
  auto bad = [&](const std::string& why) { return notPly(path, why); };
  const PlyElement* vertex = v.element;
  const uint64_t at_most = remaining / (2 * vertex->properties.size()) + 1;
  if (vertex->count > at_most) return plyTooMany(path, *vertex, at_most);
  Cloud::Ptr cloud = *makeCloud(vertex->count);
  TextScanner scan(d, h.data_pos);
  for (const auto& e : h.elements) {
    for (uint64_t k = 0; k < e.count; ++k) {
      if (&e != vertex) {  // one line per entry
        if (scan.atEnd()) return bad("element '" + e.name + "' is truncated");
        scan.endLine();
        continue;
      }
      float out[3] = {0, 0, 0};
      for (size_t i = 0; i < e.properties.size(); ++i) {
        double value = 0.0;
        if (!scan.number(value)) {
          return bad("vertex " + std::to_string(k) + " of " + std::to_string(e.count) +
                     " is missing or not a number (truncated file?)");
        }
        uint64_t items = 0;
        if (e.properties[i].list) {
          if (!(value >= 0.0 && value < 1e6)) return bad("bad list length");
          items = static_cast<uint64_t>(value);
          for (uint64_t j = 0; j < items; ++j) {
            if (!scan.number(value)) return bad("truncated list");
          }
          continue;
        }
        for (int a = 0; a < 3; ++a) {
          if (static_cast<int>(i) == v.xyz[a]) out[a] = static_cast<float>(value);
        }
      }
      (*cloud)[k] = pcl::PointXYZ(out[0], out[1], out[2]);
    }
    if (&e == vertex) break;
  }
  return cloud;
}

// Binary data (little or big endian): the elements before the vertices are skipped, whole when they hold no list.
Result<Cloud::Ptr> plyBinary(const std::string& path, const PlyHeader& h, const PlyVertex& v, const std::string& d,
                             size_t remaining) {
  auto bad = [&](const std::string& why) { return notPly(path, why); };
  const PlyElement* vertex = v.element;
  Cloud::Ptr cloud;
  const bool swap = h.format == "binary_big_endian";
  const auto* base = reinterpret_cast<const unsigned char*>(d.data() + h.data_pos);
  size_t at = 0;
  for (const auto& e : h.elements) {
    size_t fixed = 0;
    bool has_list = false;
    for (const auto& p : e.properties) {
      fixed += p.list ? scalarSize(p.count_type) : scalarSize(p.type);
      has_list |= p.list;
    }
    if (&e == vertex) {
      if (fixed == 0) return plyTooMany(path, *vertex, 0);
      if (vertex->count > (remaining - at) / fixed) return plyTooMany(path, *vertex, (remaining - at) / fixed);
      cloud = *makeCloud(vertex->count);
    } else if (!has_list) {
      if (fixed != 0 && e.count > (remaining - at) / fixed) return bad("element '" + e.name + "' is truncated");
      at += static_cast<size_t>(e.count) * fixed;
      continue;
    }
    for (uint64_t k = 0; k < e.count; ++k) {
      float out[3] = {0, 0, 0};
      for (size_t i = 0; i < e.properties.size(); ++i) {
        const PlyProperty& p = e.properties[i];
        const size_t size = p.list ? scalarSize(p.count_type) : scalarSize(p.type);
        if (size > remaining - at) return bad("element '" + e.name + "' is truncated");
        const double value = readScalar(base + at, p.list ? p.count_type : p.type, swap);
        at += size;
        if (p.list) {
          if (!(value >= 0.0)) return bad("bad list length in element '" + e.name + "'");
          const double bytes = value * static_cast<double>(scalarSize(p.type));
          if (bytes > static_cast<double>(remaining - at)) return bad("element '" + e.name + "' is truncated");
          at += static_cast<size_t>(bytes);
          continue;
        }
        for (int a = 0; a < 3; ++a) {
          if (static_cast<int>(i) == v.xyz[a]) out[a] = static_cast<float>(value);
        }
      }
      if (&e == vertex) (*cloud)[k] = pcl::PointXYZ(out[0], out[1], out[2]);
    }
    if (&e == vertex) break;
  }
  return cloud;
}

Result<Cloud::Ptr> loadPly(const std::string& path) {
  auto head = readHead(path);
  if (!head) return Error{head.error()};
  std::string d = std::move(head->data);
  const auto header = readPlyHeader(d, path);
  if (!header) return header.failure();
  const PlyHeader& h = *header;
  const auto vertex = plyVertex(h, path);
  if (!vertex) return vertex.failure();
  const uint64_t available = head->size > h.data_pos ? head->size - h.data_pos : 0;
  if (auto status = readUpTo(path, h.data_pos + plyDataBytes(h, vertex->element, available), d); !status) {
    return Error{status.error()};
  }
  const size_t remaining = h.data_pos <= d.size() ? d.size() - h.data_pos : 0;
  if (h.format == "ascii") return plyAscii(path, h, *vertex, d, remaining);
  return plyBinary(path, h, *vertex, d, remaining);
}

// ------------------------------------------------------------------------------------------------ JSON, PNG

using Rgb = std::array<uint8_t, 3>;

Rgb segmentColour(uint32_t id) {
  // Golden-ratio hues, avoiding red (rejected points) and white (candidates); HSV (s 200/255, v 230/255) to RGB.
  const double hue = std::fmod(40.0 + id * 137.508, 300.0) + 30.0;
  const double v = 230.0, s = 200.0 / 255.0;
  const double c = v * s;
  const double h = hue / 60.0;
  const double x = c * (1.0 - std::abs(std::fmod(h, 2.0) - 1.0));
  double r = 0, g = 0, b = 0;
  if (h < 1)
    r = c, g = x;
  else if (h < 2)
    r = x, g = c;
  else if (h < 3)
    g = c, b = x;
  else if (h < 4)
    g = x, b = c;
  else if (h < 5)
    r = x, b = c;
  else
    r = c, b = x;
  const double m = v - c;
  return {static_cast<uint8_t>(std::lround(r + m)), static_cast<uint8_t>(std::lround(g + m)),
          static_cast<uint8_t>(std::lround(b + m))};
}

struct Image {
  int width, height;
  std::vector<uint8_t> rgb;
  Image(int w, int h) : width(w), height(h), rgb(static_cast<size_t>(w) * h * 3, 0) {}
  void set(int u, int v, const Rgb& c) {
    if (u < 0 || v < 0 || u >= width || v >= height) return;
    std::memcpy(&rgb[(static_cast<size_t>(v) * width + u) * 3], c.data(), 3);
  }
  void line(int u0, int v0, int u1, int v1, const Rgb& c) {
    const int du = std::abs(u1 - u0), dv = -std::abs(v1 - v0);
    const int su = u0 < u1 ? 1 : -1, sv = v0 < v1 ? 1 : -1;
    for (int err = du + dv;;) {
      set(u0, v0, c);
      if (u0 == u1 && v0 == v1) break;
      const int e2 = 2 * err;
      if (e2 >= dv) err += dv, u0 += su;
      if (e2 <= du) err += du, v0 += sv;
    }
  }
  void disc(int u, int v, int r, const Rgb& c) {
    for (int dv = -r; dv <= r; ++dv) {
      for (int du = -r; du <= r; ++du) {
        if (du * du + dv * dv <= r * r) set(u + du, v + dv, c);
      }
    }
  }
};

void appendChunk(std::string& png, const char* type, const std::string& data) {
  const uint32_t n = static_cast<uint32_t>(data.size());
  const unsigned char len[4] = {static_cast<unsigned char>(n >> 24), static_cast<unsigned char>(n >> 16),
                                static_cast<unsigned char>(n >> 8), static_cast<unsigned char>(n)};
  png.append(reinterpret_cast<const char*>(len), 4);
  const std::string body = std::string(type, 4) + data;
  png += body;
  const uLong crc = crc32(0L, reinterpret_cast<const Bytef*>(body.data()), static_cast<uInt>(body.size()));
  const unsigned char c[4] = {static_cast<unsigned char>(crc >> 24), static_cast<unsigned char>(crc >> 16),
                              static_cast<unsigned char>(crc >> 8), static_cast<unsigned char>(crc)};
  png.append(reinterpret_cast<const char*>(c), 4);
}

Status writePng(const Image& image, const std::string& path) {
  std::string raw;
  raw.reserve(static_cast<size_t>(image.height) * (image.width * 3 + 1));
  for (int v = 0; v < image.height; ++v) {
    raw += '\0';  // filter: none
    raw.append(reinterpret_cast<const char*>(&image.rgb[static_cast<size_t>(v) * image.width * 3]),
               static_cast<size_t>(image.width) * 3);
  }
  uLongf size = compressBound(static_cast<uLong>(raw.size()));
  std::string packed(size, '\0');
  if (compress2(reinterpret_cast<Bytef*>(packed.data()), &size, reinterpret_cast<const Bytef*>(raw.data()),
                static_cast<uLong>(raw.size()), 6) != Z_OK) {
    return Error{path + ": cannot compress the image"};
  }
  packed.resize(size);
  std::string png("\x89PNG\r\n\x1a\n", 8);
  std::string header(13, '\0');
  for (int i = 0; i < 4; ++i) {
    header[i] = static_cast<char>(static_cast<uint32_t>(image.width) >> (24 - 8 * i));
    header[4 + i] = static_cast<char>(static_cast<uint32_t>(image.height) >> (24 - 8 * i));
  }
  header[8] = 8;  // bit depth
  header[9] = 2;  // colour type: RGB
  appendChunk(png, "IHDR", header);
  appendChunk(png, "IDAT", packed);
  appendChunk(png, "IEND", "");
  std::ofstream out(path, std::ios::binary);
  out.write(png.data(), static_cast<std::streamsize>(png.size()));
  if (!out) return Error{path + ": cannot write the image"};
  return Status::Ok();
}

}  // namespace

Result<Cloud::Ptr> loadCloud(const std::string& path) {
  const std::string ext = lowerExtension(path);
  if (ext == "pcd") return loadPcd(path);
  if (ext == "ply") return loadPly(path);
  return loadXyzText(path);
}

std::string toJson(const LeafSegmentation& result) {
  Json j;
  j["segments"] = Json::array();
  for (const auto& s : result.segments) {
    j["segments"].push_back({{"id", s.id},
                             {"points", s.points},
                             {"area_m2", s.area_m2},
                             {"centroid", jsonArray(s.centroid)},
                             {"length_m", s.length_m},
                             {"width_m", s.width_m},
                             {"elongation", s.elongation}});
  }
  j["candidates"] = Json::array();
  for (const auto& c : result.candidates) {
    j["candidates"].push_back({{"segment", c.segment},
                               {"position", jsonArray(c.position)},
                               {"normal", jsonArray(c.normal)},
                               {"rms_m", c.rms_m},
                               {"supervoxel_points", c.supervoxel_points},
                               {"patch_radius_m", c.patch_radius_m},
                               {"patch_rms_m", c.patch_rms_m},
                               {"patch_curvature_per_m", c.patch_curvature_per_m},
                               {"edge_distance_m", c.edge_distance_m},
                               {"score", c.score}});
  }
  const auto& t = result.timings;
  j["timing_ms"] = {{"preprocess", t.preprocess_ms},   {"neighbours", t.neighbours_ms},
                    {"normals", t.normals_ms},         {"region_growing", t.region_growing_ms},
                    {"supervoxels", t.supervoxels_ms}, {"total", t.total_ms}};
  j["points"] = result.cloud ? result.cloud->size() : 0;
  j["rejected_clusters"] = {{"size", result.rejected_clusters_size},
                            {"position", result.rejected_clusters_position},
                            {"shape", result.rejected_clusters_shape},
                            {"soil", result.rejected_clusters_soil}};
  const auto& r = result.rejected_candidates;
  j["rejected_candidates"] = {{"small_or_rough_supervoxel", r.small_or_rough_supervoxel},
                              {"near_edge", r.near_edge},
                              {"rough_patch", r.rough_patch},
                              {"curved_patch", r.curved_patch},
                              {"tilted", r.tilted},
                              {"round_organ", r.round_organ}};
  const auto& f = result.figures;
  j["measured"] = {{"spacing_m", f.spacing_m},
                   {"noise_m", f.noise_m},
                   {"soil_found", f.soil_found},
                   {"soil_height_m", f.soil_height_m},
                   {"samples", f.samples}};
  const auto& u = result.parameters;
  j["parameters"] = {{"auto_resolution", u.auto_resolution},
                     {"preset", u.preset},
                     {"voxel_size_m", u.voxel_size_m},
                     {"normal_neighbours", u.normal_neighbours},
                     {"rg_neighbours", u.rg_neighbours},
                     {"min_cluster_points", u.min_cluster_points},
                     {"max_cluster_points", u.max_cluster_points},
                     {"sv_voxel_resolution_m", u.sv_voxel_resolution_m},
                     {"sv_seed_resolution_m", u.sv_seed_resolution_m},
                     {"sv_min_points", u.sv_min_points},
                     {"max_plane_rms_m", u.max_plane_rms_m},
                     {"patch_radius_m", u.patch_radius_m}};
  j["warnings"] = result.warnings;
  j["empty_reason"] = result.empty_reason;
  return jsonText(j) + "\n";
}

Status writeTopViewPng(const LeafSegmentation& result, const std::string& path, double pixel_m) {
  if (!result.cloud || result.cloud->empty()) return Error{"top view: no points to draw"};
  if (!(pixel_m > 0.0)) return Error{"top view: pixel size must be positive"};
  constexpr int kMaxSidePixels = 8000;
  constexpr int kMarginPixels = 10;
  float x_lo = std::numeric_limits<float>::max(), y_lo = x_lo, x_hi = std::numeric_limits<float>::lowest(), y_hi = x_hi;
  for (const auto& p : *result.cloud) {
    x_lo = std::min(x_lo, p.x);
    x_hi = std::max(x_hi, p.x);
    y_lo = std::min(y_lo, p.y);
    y_hi = std::max(y_hi, p.y);
  }
  const double scale = std::max({pixel_m, (x_hi - x_lo) / (kMaxSidePixels - 2.0 * kMarginPixels),
                                 (y_hi - y_lo) / (kMaxSidePixels - 2.0 * kMarginPixels)});
  const int width = static_cast<int>((x_hi - x_lo) / scale) + 2 * kMarginPixels + 1;
  const int height = static_cast<int>((y_hi - y_lo) / scale) + 2 * kMarginPixels + 1;
  auto pixel = [&](double x, double y) {
    return std::array<int, 2>{static_cast<int>((x - x_lo) / scale) + kMarginPixels,
                              height - 1 - (static_cast<int>((y - y_lo) / scale) + kMarginPixels)};
  };
  Image image(width, height);
  std::vector<float> top(static_cast<size_t>(width) * height, -std::numeric_limits<float>::max());
  // Highest point wins, as seen from above; a point covers about one voxel.
  const int radius = std::max(0, static_cast<int>(std::lround(0.5 * 0.001 / scale)));
  const Rgb red = {255, 0, 0};
  for (size_t i = 0; i < result.cloud->size(); ++i) {
    const auto& p = (*result.cloud)[i];
    const auto c = pixel(p.x, p.y);
    const int label = i < result.labels.size() ? result.labels[i] : -1;
    const Rgb colour = label >= 0 ? segmentColour(static_cast<uint32_t>(label)) : red;
    for (int dy = -radius; dy <= radius; ++dy) {
      for (int dx = -radius; dx <= radius; ++dx) {
        const int u = c[0] + dx, v = c[1] + dy;
        if (u < 0 || v < 0 || u >= width || v >= height) continue;
        float& z = top[static_cast<size_t>(v) * width + u];
        if (z > p.z) continue;
        z = p.z;
        image.set(u, v, colour);
      }
    }
  }
  const int dot = std::max(2, static_cast<int>(std::lround(0.0015 / scale)));
  const double arrow_m = 0.01;
  const Rgb white = {255, 255, 255};
  for (const auto& c : result.candidates) {
    const auto from = pixel(c.position.x(), c.position.y());
    const auto to = pixel(c.position.x() + arrow_m * c.normal.x(), c.position.y() + arrow_m * c.normal.y());
    image.line(from[0], from[1], to[0], to[1], white);
    image.disc(from[0], from[1], dot, white);
  }
  return writePng(image, path);
}

}  // namespace leaf_probe
