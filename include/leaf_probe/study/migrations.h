// Schema migrations of a study file: numbered steps of SQL, applied in order inside one transaction, the file's
// PRAGMA user_version naming the last one applied (0 for a new, empty file).
#pragma once

#include <string>
#include <vector>

#include "leaf_probe/common/result.h"

struct sqlite3;

namespace leaf_probe::study {

struct MigrationStep {
  int to_version = 0;  // the user_version after this step; strictly increasing along a list
  std::string sql;     // one or more statements
};

/// The study schema's steps from version 0 on; the last one's to_version is kSchemaVersion.
std::vector<MigrationStep> schemaMigrations();

/// The file's PRAGMA user_version.
Result<int> userVersion(sqlite3* db);

/// Applies, in order and in ONE transaction, every step whose to_version exceeds the file's user_version, and sets
/// user_version to the last one: either all of them are applied or none. A file newer than the last step is refused
/// naming both versions. Returns the version the file has afterwards.
Result<int> applyMigrations(sqlite3* db, const std::vector<MigrationStep>& steps);

}  // namespace leaf_probe::study
