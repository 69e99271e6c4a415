#include "leaf_probe/common/package_paths.h"

#include <cstdlib>

namespace leaf_probe {

std::string packageDir() {
  const char* overridden = std::getenv("LEAF_PROBE_DIR");
  if (overridden != nullptr && *overridden != '\0') return overridden;
  return LEAF_PROBE_SOURCE_DIR;
}

std::string configDir() { return packageDir() + "/config"; }

}  // namespace leaf_probe
