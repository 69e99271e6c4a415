// One 64-bit key per integer grid cell (21 bits an axis, offset so negative cells pack too: +-1,048,576 cells, far
// beyond a chamber at millimetre cells): the one cell key of every grid and hash set (PointGrid, the segmenter's grids,
// plant separation and clustering, leaf tracking, view gain, observed space, coverage).
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace leaf_probe {

constexpr int kCellKeyBits = 21;
constexpr int64_t kCellKeyOffset = int64_t{1} << (kCellKeyBits - 1);
constexpr int64_t kCellKeyMask = (int64_t{1} << kCellKeyBits) - 1;

inline int64_t cellKey(int64_t i, int64_t j, int64_t k) {
  return (((i + kCellKeyOffset) & kCellKeyMask) << (2 * kCellKeyBits)) |
         (((j + kCellKeyOffset) & kCellKeyMask) << kCellKeyBits) | ((k + kCellKeyOffset) & kCellKeyMask);
}
inline int64_t cellKey(const Eigen::Vector3i& c) { return cellKey(c.x(), c.y(), c.z()); }

/// The cell a key was made from (cellKey's inverse inside its range).
inline Eigen::Vector3i cellOfKey(int64_t key) {
  const auto axis = [key](int shift) { return static_cast<int>(((key >> shift) & kCellKeyMask) - kCellKeyOffset); };
  return {axis(2 * kCellKeyBits), axis(kCellKeyBits), axis(0)};
}

}  // namespace leaf_probe
