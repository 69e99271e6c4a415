// The host's byte order, for reading sensor buffers that say theirs (PointCloud2 and Image is_bigendian).
#pragma once

#include <cstdint>
#include <cstring>

namespace leaf_probe {

inline bool hostBigEndian() {
  const uint16_t probe = 1;
  uint8_t first = 0;
  std::memcpy(&first, &probe, 1);
  return first == 0;
}

}  // namespace leaf_probe
