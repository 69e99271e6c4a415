// Where the package's files (config/, test/data/) are at run time.
#pragma once

#include <string>

namespace leaf_probe {

/// The leaf_probe package folder: $LEAF_PROBE_DIR when set (an install space, a copied config tree), else the
/// source folder this build came from.
std::string packageDir();

/// packageDir() + "/config".
std::string configDir();

}  // namespace leaf_probe
