#include "leaf_probe/planning/roadmap.h"

#include <flann/flann.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <mutex>
#include <random>
#include <sstream>

#include "leaf_probe/common/parallel.h"

namespace leaf_probe {

namespace {

constexpr char kMagic[8] = {'L', 'P', 'R', 'M', 'C', 'E', 'R', 'M'};
constexpr int kMaxNodes = 1000000;
constexpr int kMaxNeighbours = 200;
constexpr int kMaxThreads = 64;

// FNV-1a over bytes: used for the model/parameter hash (small inputs).
class Fnv1a {
 public:
  void add(const void* data, size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) {
      h_ ^= p[i];
      h_ *= 1099511628211ull;
    }
  }
  template <typename T>
  void addValue(const T& v) {
    add(&v, sizeof(T));
  }
  uint64_t value() const { return h_; }

 private:
  uint64_t h_ = 14695981039346656037ull;
};

// Word-wise checksum for the large payload: fast enough to verify ~150 MB within the load budget.
class Checksum {
 public:
  void add(const void* data, size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    size_t i = 0;
    for (; i + 8 <= n; i += 8) {
      uint64_t w;
      std::memcpy(&w, p + i, 8);
      mix(w);
    }
    uint64_t tail = 0;
    std::memcpy(&tail, p + i, n - i);
    mix(tail ^ (static_cast<uint64_t>(n - i) << 56));
  }
  uint64_t value() const { return h_ ^ (h_ >> 31); }

 private:
  void mix(uint64_t w) {
    h_ ^= w * 0x9E3779B97F4A7C15ull;
    h_ = (h_ << 27 | h_ >> 37) * 0xC2B2AE3D27D4EB4Full + 0x165667B19E3779F9ull;
  }
  uint64_t h_ = 0x27D4EB2F165667C5ull;
};

struct FileHeader {
  char magic[8];
  uint32_t version;
  uint32_t header_bytes;
  uint64_t hash;
  int32_t nodes_param;
  int32_t neighbours;
  uint64_t seed;
  double grid_min[3];
  double grid_max[3];
  double cell_size_m;
  double max_sample_motion_m;
  int32_t max_extra_bisections;
  int32_t reserved;
  double self_collision_motion_m;
  double sample_lower[kNumJoints];
  double sample_upper[kNumJoints];
  uint64_t num_nodes;
  uint64_t num_edges;
  uint64_t num_cells;
  uint64_t num_entries;
  uint64_t encoded_bytes;  ///< size of the delta/varint-coded cell -> edge lists
  double build_s;
};

// Appends the LEB128 delta coding of one ascending list (first value relative to -1).
void encodeList(const uint32_t* begin, const uint32_t* end, std::vector<uint8_t>& bytes) {
  int64_t prev = -1;
  for (const uint32_t* it = begin; it != end; ++it) {
    uint32_t d = static_cast<uint32_t>(static_cast<int64_t>(*it) - prev);
    prev = *it;
    while (d >= 0x80) {
      bytes.push_back(static_cast<uint8_t>(d | 0x80));
      d >>= 7;
    }
    bytes.push_back(static_cast<uint8_t>(d));
  }
}

// Decodes and validates the coded lists of a file into rm.cell_edges (sized from the per-cell entry counts):
// well-formed varints, strictly ascending, in range, exactly the coded bytes of each cell.
bool decodeCellLists(const std::vector<uint32_t>& lengths, const std::vector<uint8_t>& bytes, uint64_t num_edges,
                     Roadmap& rm) {
  const uint8_t* p = bytes.data();
  uint32_t* out = rm.cell_edges.data();
  for (size_t c = 0; c < lengths.size(); ++c) {
    const uint8_t* end = p + lengths[c];
    uint32_t* const cell_end = rm.cell_edges.data() + rm.cell_offsets[c + 1];
    uint32_t edge = ~0u;
    while (p < end) {
      uint32_t d = *p++;
      if (d & 0x80u) {
        d &= 0x7fu;
        int shift = 7;
        for (;;) {
          if (p == end || shift > 28) return false;
          const uint32_t b = *p++;
          d |= (b & 0x7fu) << shift;
          if (!(b & 0x80u)) break;
          shift += 7;
        }
      }
      if (d == 0 || out == cell_end) return false;
      edge += d;
      *out++ = edge;
    }
    if (out != cell_end) return false;
    if (out != rm.cell_edges.data() + rm.cell_offsets[c] && edge >= num_edges) return false;
  }
  return true;
}
}  // namespace

Status validateBuildConfig(const RoadmapBuildConfig& c, const JointLimits& limits) {
  std::ostringstream os;
  if (c.nodes < 2 || c.nodes > kMaxNodes) os << "nodes = " << c.nodes << " is outside [2, " << kMaxNodes << "]; ";
  if (c.neighbours < 1 || c.neighbours > kMaxNeighbours) {
    os << "neighbours = " << c.neighbours << " is outside [1, " << kMaxNeighbours << "]; ";
  }
  if (c.threads < 1 || c.threads > kMaxThreads) os << "threads = " << c.threads << " is outside [1, 64]; ";
  if (c.max_attempts_per_node < 1) os << "max_attempts_per_node must be >= 1; ";
  if (!c.sample_lower_rad.allFinite() || !c.sample_upper_rad.allFinite() ||
      (c.sample_upper_rad.array() < c.sample_lower_rad.array()).any()) {
    os << "sampling ranges must be finite with upper >= lower; ";
  } else if ((c.sample_lower_rad.array() < limits.lower.array()).any() ||
             (c.sample_upper_rad.array() > limits.upper.array()).any()) {
    os << "sampling ranges exceed the joint limits; ";
  }
  if (!(c.swept.max_sample_motion_m > 1e-4 && c.swept.max_sample_motion_m < 1.0)) {
    os << "max_sample_motion_m must lie in (1e-4, 1) m; ";
  }
  if (!(c.swept.self_collision_motion_m > 1e-4 && c.swept.self_collision_motion_m < 1.0)) {
    os << "self_collision_motion_m must lie in (1e-4, 1) m; ";
  }
  if (c.swept.max_extra_bisections < 0 || c.swept.max_extra_bisections > 8) os << "max_extra_bisections in [0, 8]; ";
  if (Status g = validateGridConfig(c.grid); !g) os << g.error() << "; ";
  const std::string msg = os.str();
  if (!msg.empty()) return Error{"invalid roadmap build config: " + msg.substr(0, msg.size() - 2)};
  return Status::Ok();
}

uint64_t roadmapHash(const ArmModel& arm, const RoadmapBuildConfig& c) {
  Fnv1a h;
  h.addValue(kRoadmapFormatVersion);
  // What decides the edge verdicts beyond the parameters below: 2 = the DH motion bound (MotionBound, 2026-12).
  // A roadmap from an older checker is still collision-free (its bound was looser) but not the one this code
  // builds, so it is rebuilt.
  constexpr uint32_t kEdgeCheckerVersion = 2;
  h.addValue(kEdgeCheckerVersion);
  h.add(arm.identity().data(), arm.identity().size());
  h.addValue(c.nodes);
  h.addValue(c.neighbours);
  h.addValue(c.seed);
  h.addValue(c.max_attempts_per_node);
  for (int j = 0; j < kNumJoints; ++j) {
    h.addValue(c.sample_lower_rad[j]);
    h.addValue(c.sample_upper_rad[j]);
  }
  for (int a = 0; a < 3; ++a) {
    h.addValue(c.grid.min_m[static_cast<size_t>(a)]);
    h.addValue(c.grid.max_m[static_cast<size_t>(a)]);
  }
  h.addValue(c.grid.cell_size_m);
  h.addValue(c.swept.max_sample_motion_m);
  h.addValue(c.swept.max_extra_bisections);
  h.addValue(c.swept.self_collision_motion_m);
  // Thread count is deliberately not hashed: it does not change the result.
  return h.value();
}

std::string rebuildCommand(const RoadmapBuildConfig& c, const std::string& out_path) {
  std::ostringstream os;
  os << "build_roadmap --nodes " << c.nodes << " --neighbours " << c.neighbours << " --seed " << c.seed
     << " --config config/planner.yaml --out " << out_path;
  return os.str();
}

namespace {

// 1. Nodes: uniform samples inside the ranges, rejecting self-collisions (sequential, so the seed alone fixes the
// node set).
Status sampleNodes(const ArmModel& arm, const RoadmapBuildConfig& config, const ProgressFn& progress, Roadmap& rm) {
  std::mt19937_64 rng(config.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const JointVector span = config.sample_upper_rad - config.sample_lower_rad;
  rm.nodes.reserve(static_cast<size_t>(config.nodes));
  const uint64_t max_attempts =
      static_cast<uint64_t>(config.nodes) * static_cast<uint64_t>(config.max_attempts_per_node);
  while (rm.nodes.size() < static_cast<size_t>(config.nodes)) {
    if (rm.stats.sample_attempts >= max_attempts) {
      return Error{"roadmap build: only " + std::to_string(rm.nodes.size()) + " self-collision-free nodes in " +
                   std::to_string(rm.stats.sample_attempts) + " attempts; widen the sampling ranges"};
    }
    ++rm.stats.sample_attempts;
    JointVector q;
    for (int j = 0; j < kNumJoints; ++j) q[j] = config.sample_lower_rad[j] + unit(rng) * span[j];
    if (arm.inSelfCollision(q)) continue;
    rm.nodes.push_back(q);
    if (progress && rm.nodes.size() % 256 == 0) progress("nodes", rm.nodes.size(), static_cast<size_t>(config.nodes));
  }
  if (progress) progress("nodes", rm.nodes.size(), rm.nodes.size());
  return Status::Ok();
}

// 2. Candidate edges: K nearest neighbours in joint space (exact FLANN kd-tree), undirected, deduplicated, sorted.
std::vector<std::array<uint32_t, 2>> candidateEdges(const std::vector<JointVector>& nodes, int neighbours) {
  const size_t n = nodes.size();
  const int k = std::min<int>(neighbours, static_cast<int>(n) - 1);
  std::vector<double> data(n * kNumJoints);
  for (size_t i = 0; i < n; ++i) std::copy(nodes[i].data(), nodes[i].data() + kNumJoints, &data[i * kNumJoints]);
  flann::Matrix<double> points(data.data(), n, kNumJoints);
  flann::Index<flann::L2<double>> index(points, flann::KDTreeSingleIndexParams(10));
  index.buildIndex();
  std::vector<size_t> nn_storage(n * static_cast<size_t>(k + 1));
  std::vector<double> dist_storage(n * static_cast<size_t>(k + 1));
  flann::Matrix<size_t> nn(nn_storage.data(), n, static_cast<size_t>(k + 1));
  flann::Matrix<double> dists(dist_storage.data(), n, static_cast<size_t>(k + 1));
  flann::SearchParams sp(flann::FLANN_CHECKS_UNLIMITED);
  sp.cores = 1;
  index.knnSearch(points, nn, dists, static_cast<size_t>(k + 1), sp);
  std::vector<std::array<uint32_t, 2>> candidates;
  candidates.reserve(n * static_cast<size_t>(k));
  for (size_t i = 0; i < n; ++i) {
    for (int c = 0; c <= k; ++c) {
      const size_t j = nn[i][static_cast<size_t>(c)];
      if (j == i || j >= n) continue;
      candidates.push_back({static_cast<uint32_t>(std::min(i, j)), static_cast<uint32_t>(std::max(i, j))});
    }
  }
  std::sort(candidates.begin(), candidates.end());
  candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
  return candidates;
}

/// Per candidate edge: free of self-collision, and the grid cells its swept volume touches.
struct EdgeSweeps {
  std::vector<std::vector<uint32_t>> cells;
  std::vector<char> ok;
};

// 3. Swept volumes (and self-collision along each edge) in parallel; results land in per-edge slots, so the outcome
// does not depend on the number of threads or their timing.
EdgeSweeps sweepEdges(const SweptVolume& swept, const std::vector<JointVector>& nodes,
                      const std::vector<std::array<uint32_t, 2>>& candidates, int threads, const ProgressFn& progress) {
  EdgeSweeps out;
  out.cells.resize(candidates.size());
  out.ok.assign(candidates.size(), 0);
  const size_t workers = workerCount(candidates.size(), threads);
  std::vector<SweptScratch> scratch(workers);
  std::vector<std::vector<uint32_t>> cells(workers);
  ParallelProgress report;
  if (progress) report = [&](size_t done, size_t total) { progress("edges", done, total); };
  constexpr size_t kChunk = 16;
  parallelForWorkers(
      candidates.size(), threads,
      [&](size_t worker, size_t e) {
        const JointVector& a = nodes[candidates[e][0]];
        const JointVector& b = nodes[candidates[e][1]];
        if (swept.edgeCells(a, b, true, scratch[worker], cells[worker])) {
          out.ok[e] = 1;
          out.cells[e].assign(cells[worker].begin(), cells[worker].end());
        }
      },
      kChunk, report);
  return out;
}

// 4. Keep the self-collision-free edges; weights; cell -> edge CSR (edge indices ascend within each cell because
// edges are visited in order). Frees each edge's cells once they are in the CSR.
void keepFreeEdges(const ArmModel& arm, const GridGeometry& grid,
                   const std::vector<std::array<uint32_t, 2>>& candidates, EdgeSweeps& sweeps, Roadmap& rm) {
  std::vector<uint64_t> counts(grid.numCells() + 1, 0);
  for (size_t e = 0; e < candidates.size(); ++e) {
    if (!sweeps.ok[e]) {
      ++rm.stats.self_colliding_edges;
      continue;
    }
    rm.edges.push_back(candidates[e]);
    rm.weights.push_back(referenceDistance(arm.referencePoints(rm.nodes[candidates[e][0]]),
                                           arm.referencePoints(rm.nodes[candidates[e][1]])));
    for (uint32_t c : sweeps.cells[e]) ++counts[c + 1];
  }
  for (size_t c = 1; c < counts.size(); ++c) counts[c] += counts[c - 1];
  const std::vector<uint64_t> offsets = counts;
  std::vector<uint32_t> entries(offsets.back());
  uint32_t id = 0;
  for (size_t e = 0; e < candidates.size(); ++e) {
    if (!sweeps.ok[e]) continue;
    for (uint32_t c : sweeps.cells[e]) entries[counts[c]++] = id;
    std::vector<uint32_t>().swap(sweeps.cells[e]);
    ++id;
  }
  rm.cell_offsets = offsets;
  rm.cell_edges = std::move(entries);
}

}  // namespace

Result<Roadmap> buildRoadmap(const ArmModel& arm, const RoadmapBuildConfig& config, const ProgressFn& progress) {
  if (Status s = validateBuildConfig(config, arm.limits()); !s) return Error{s.error()};
  const auto t_start = std::chrono::steady_clock::now();
  Roadmap rm;
  rm.config = config;
  rm.hash = roadmapHash(arm, config);
  if (Status s = sampleNodes(arm, config, progress, rm); !s) return s.failure();
  const std::vector<std::array<uint32_t, 2>> candidates = candidateEdges(rm.nodes, config.neighbours);
  rm.stats.candidate_edges = candidates.size();
  const GridGeometry grid(config.grid);
  const SweptVolume swept(arm, grid, config.swept);
  EdgeSweeps sweeps = sweepEdges(swept, rm.nodes, candidates, config.threads, progress);
  keepFreeEdges(arm, grid, candidates, sweeps, rm);
  rm.stats.build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return rm;
}

Status saveRoadmap(const Roadmap& rm, const std::string& path) {
  FileHeader h{};
  std::memcpy(h.magic, kMagic, sizeof(kMagic));
  h.version = kRoadmapFormatVersion;
  h.header_bytes = sizeof(FileHeader);
  h.hash = rm.hash;
  h.nodes_param = rm.config.nodes;
  h.neighbours = rm.config.neighbours;
  h.seed = rm.config.seed;
  for (int a = 0; a < 3; ++a) {
    h.grid_min[a] = rm.config.grid.min_m[static_cast<size_t>(a)];
    h.grid_max[a] = rm.config.grid.max_m[static_cast<size_t>(a)];
  }
  h.cell_size_m = rm.config.grid.cell_size_m;
  h.max_sample_motion_m = rm.config.swept.max_sample_motion_m;
  h.max_extra_bisections = rm.config.swept.max_extra_bisections;
  h.self_collision_motion_m = rm.config.swept.self_collision_motion_m;
  for (int j = 0; j < kNumJoints; ++j) {
    h.sample_lower[j] = rm.config.sample_lower_rad[j];
    h.sample_upper[j] = rm.config.sample_upper_rad[j];
  }
  h.num_nodes = rm.nodes.size();
  h.num_edges = rm.edges.size();
  h.num_cells = rm.numCells();
  h.num_entries = rm.cell_edges.size();
  std::vector<uint32_t> counts(rm.numCells()), lengths(rm.numCells());
  std::vector<uint8_t> coded;
  coded.reserve(rm.cell_edges.size() + rm.cell_edges.size() / 8);
  for (size_t c = 0; c < lengths.size(); ++c) {
    const size_t before = coded.size();
    encodeList(rm.cell_edges.data() + rm.cell_offsets[c], rm.cell_edges.data() + rm.cell_offsets[c + 1], coded);
    counts[c] = static_cast<uint32_t>(rm.cell_offsets[c + 1] - rm.cell_offsets[c]);
    lengths[c] = static_cast<uint32_t>(coded.size() - before);
  }
  h.encoded_bytes = coded.size();
  h.build_s = rm.stats.build_s;

  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) return Error{"cannot write roadmap file " + tmp};
  Checksum sum;
  bool ok = true;
  auto put = [&](const void* data, size_t bytes) {
    if (bytes == 0) return;
    sum.add(data, bytes);
    ok = ok && std::fwrite(data, 1, bytes, f) == bytes;
  };
  put(&h, sizeof(h));
  put(rm.nodes.data(), rm.nodes.size() * sizeof(JointVector));
  put(rm.edges.data(), rm.edges.size() * sizeof(rm.edges[0]));
  put(rm.weights.data(), rm.weights.size() * sizeof(double));
  put(counts.data(), counts.size() * sizeof(uint32_t));
  put(lengths.data(), lengths.size() * sizeof(uint32_t));
  put(coded.data(), coded.size());
  const uint64_t checksum = sum.value();
  ok = ok && std::fwrite(&checksum, 1, sizeof(checksum), f) == sizeof(checksum);
  ok = (std::fclose(f) == 0) && ok;
  if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    return Error{"failed writing roadmap file " + path};
  }
  return Status::Ok();
}

namespace {

// Why a roadmap file's header does not fit this build, the hash asked for or the file's size; empty if it fits.
std::string headerMismatch(const FileHeader& h, uint64_t expected_hash, long file_size) {
  if (std::memcmp(h.magic, kMagic, sizeof(kMagic)) != 0) return "not a leaf_probe roadmap file";
  if (h.version != kRoadmapFormatVersion || h.header_bytes != sizeof(FileHeader)) {
    return "format version " + std::to_string(h.version) + ", this build reads version " +
           std::to_string(kRoadmapFormatVersion);
  }
  if (h.hash != expected_hash) {
    return "built for another robot model (URDF) or other build parameters (file: N=" + std::to_string(h.nodes_param) +
           " K=" + std::to_string(h.neighbours) + " seed=" + std::to_string(h.seed) + ")";
  }
  // Every count is bounded by the file size first, so the byte arithmetic below cannot overflow.
  const uint64_t fsize = static_cast<uint64_t>(file_size);
  if (h.num_nodes > fsize || h.num_edges > fsize || h.num_cells > fsize || h.num_entries > fsize ||
      h.encoded_bytes > fsize) {
    return "header sizes exceed the file size (truncated or corrupt)";
  }
  const uint64_t expected_bytes = sizeof(h) + h.num_nodes * sizeof(JointVector) +
                                  h.num_edges * (2 * sizeof(uint32_t) + sizeof(double)) +
                                  2 * h.num_cells * sizeof(uint32_t) + h.encoded_bytes + sizeof(uint64_t);
  if (expected_bytes != fsize)
    return "size " + std::to_string(file_size) + " bytes does not match its header (truncated?)";
  return "";
}

// The build parameters and build time the header records (its hash covers the parameters).
void configFromHeader(const FileHeader& h, Roadmap& rm) {
  rm.hash = h.hash;
  rm.config.nodes = h.nodes_param;
  rm.config.neighbours = h.neighbours;
  rm.config.seed = h.seed;
  for (int a = 0; a < 3; ++a) {
    rm.config.grid.min_m[static_cast<size_t>(a)] = h.grid_min[a];
    rm.config.grid.max_m[static_cast<size_t>(a)] = h.grid_max[a];
  }
  rm.config.grid.cell_size_m = h.cell_size_m;
  rm.config.swept.max_sample_motion_m = h.max_sample_motion_m;
  rm.config.swept.max_extra_bisections = h.max_extra_bisections;
  rm.config.swept.self_collision_motion_m = h.self_collision_motion_m;
  for (int j = 0; j < kNumJoints; ++j) {
    rm.config.sample_lower_rad[j] = h.sample_lower[j];
    rm.config.sample_upper_rad[j] = h.sample_upper[j];
  }
  rm.stats.build_s = h.build_s;
}

/// The cell -> edge lists as stored: per cell its entry count and coded length, then the coded bytes.
struct StoredCellLists {
  std::vector<uint32_t> counts, lengths;
  std::vector<uint8_t> coded;
};

// Reads the body after the header `h` (nodes, edges, weights, the coded cell lists) and checks the checksum over
// header and body; why not, or empty.
std::string readBody(std::FILE* f, const FileHeader& h, Roadmap& rm, StoredCellLists& cells) {
  Checksum sum;
  sum.add(&h, sizeof(h));
  bool ok = true;
  auto get = [&](void* data, size_t bytes) {
    if (bytes == 0) return;
    ok = ok && std::fread(data, 1, bytes, f) == bytes;
    if (ok) sum.add(data, bytes);
  };
  rm.nodes.resize(h.num_nodes);
  rm.edges.resize(h.num_edges);
  rm.weights.resize(h.num_edges);
  cells.counts.resize(h.num_cells);
  cells.lengths.resize(h.num_cells);
  cells.coded.resize(h.encoded_bytes);
  get(rm.nodes.data(), rm.nodes.size() * sizeof(JointVector));
  get(rm.edges.data(), rm.edges.size() * sizeof(rm.edges[0]));
  get(rm.weights.data(), rm.weights.size() * sizeof(double));
  get(cells.counts.data(), cells.counts.size() * sizeof(uint32_t));
  get(cells.lengths.data(), cells.lengths.size() * sizeof(uint32_t));
  get(cells.coded.data(), cells.coded.size());
  uint64_t stored = 0;
  ok = ok && std::fread(&stored, 1, sizeof(stored), f) == sizeof(stored);
  if (!ok) return "read error (truncated?)";
  if (stored != sum.value()) return "checksum mismatch (corrupt file)";
  return "";
}

// Structural sanity, so that a file with a forged checksum still cannot index out of bounds; decodes the cell
// lists into rm. Why not, or empty.
std::string decodeStructure(const FileHeader& h, const StoredCellLists& cells, Roadmap& rm) {
  for (const auto& e : rm.edges) {
    if (e[0] >= rm.nodes.size() || e[1] >= rm.nodes.size()) return "edge refers to a missing node";
  }
  rm.cell_offsets.assign(h.num_cells + 1, 0);
  uint64_t coded_total = 0;
  for (size_t c = 0; c < cells.counts.size(); ++c) {
    rm.cell_offsets[c + 1] = rm.cell_offsets[c] + cells.counts[c];
    coded_total += cells.lengths[c];
  }
  bool lists_ok = rm.cell_offsets.back() == h.num_entries && coded_total == cells.coded.size();
  if (lists_ok) {
    rm.cell_edges.resize(h.num_entries);
    lists_ok = decodeCellLists(cells.lengths, cells.coded, rm.edges.size(), rm);
  }
  if (!lists_ok) return "inconsistent cell -> edge lists (corrupt file)";
  if (GridGeometry(rm.config.grid).numCells() != rm.numCells()) return "grid size mismatch";
  return "";
}

}  // namespace

Result<Roadmap> loadRoadmap(const std::string& path, uint64_t expected_hash, const std::string& rebuild_hint) {
  const std::string refuse = "refusing roadmap file " + path + ": ";
  const std::string how = "; rebuild it with: " + rebuild_hint;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return Error{refuse + "cannot open it" + how};
  struct Closer {
    std::FILE* f;
    ~Closer() { std::fclose(f); }
  } closer{f};
  std::fseek(f, 0, SEEK_END);
  const long file_size = std::ftell(f);
  std::fseek(f, 0, SEEK_SET);
  FileHeader h{};
  if (file_size < static_cast<long>(sizeof(h)) || std::fread(&h, 1, sizeof(h), f) != sizeof(h)) {
    return Error{refuse + "too short to be a roadmap (truncated?)" + how};
  }
  if (const std::string why = headerMismatch(h, expected_hash, file_size); !why.empty()) {
    return Error{refuse + why + how};
  }
  Roadmap rm;
  configFromHeader(h, rm);
  StoredCellLists cells;
  if (const std::string why = readBody(f, h, rm, cells); !why.empty()) return Error{refuse + why + how};
  if (const std::string why = decodeStructure(h, cells, rm); !why.empty()) return Error{refuse + why + how};
  return rm;
}

ProgressFn stderrProgressBar() {
  auto last = std::make_shared<std::chrono::steady_clock::time_point>();
  auto start = std::make_shared<std::chrono::steady_clock::time_point>(std::chrono::steady_clock::now());
  return [last, start](const char* stage, size_t done, size_t total) {
    const auto now = std::chrono::steady_clock::now();
    if (done < total && now - *last < std::chrono::milliseconds(100)) return;
    *last = now;
    constexpr int kWidth = 40;
    const double frac = total == 0 ? 1.0 : static_cast<double>(done) / static_cast<double>(total);
    const int filled = static_cast<int>(frac * kWidth);
    std::fprintf(stderr, "\r%-6s [%s%s] %3d%% %zu/%zu %.1f s", stage,
                 std::string(static_cast<size_t>(filled), '#').c_str(),
                 std::string(static_cast<size_t>(kWidth - filled), ' ').c_str(), static_cast<int>(frac * 100.0), done,
                 total, std::chrono::duration<double>(now - *start).count());
    if (done >= total) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  };
}

}  // namespace leaf_probe
