// The store's schema, as an ordered list of migrations. A database records
// each version it has applied in `schema_version`; start-up applies the ones
// it lacks, in order, each in its own transaction.
#pragma once

#include <stdexcept>
#include <string>

#include "store/sqlite.hpp"

namespace peridyn::server {

// Thrown when the file is not a peridyn store, or one written by a newer peridynd.
class ForeignDatabase : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// 'PDYD': set once on creation, checked on every open.
inline constexpr int kApplicationId = 0x50445944;

int latest_schema_version();

// Checks the file is ours (or empty) and not newer than this build knows,
// without writing to it; then enables WAL and applies missing migrations.
// Returns the schema version now in place.
int migrate(Database& db, const std::string& path);

// Puts the file in incremental auto-vacuum mode (PRAGMA incremental_vacuum then
// returns freed pages to the file system); on a file made before migration 7
// this is one VACUUM. false, with a warning on stderr, when that failed.
bool enable_incremental_vacuum(Database& db, const std::string& path);

}  // namespace peridyn::server
