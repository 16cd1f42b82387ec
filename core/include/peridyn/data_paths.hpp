// Where peridyn's data files are found at run time. An installed tree
// (deploy/install.sh) keeps them in PREFIX/share/peridyn/, beside PREFIX/bin/ where
// the executables are; a build tree has none there and reads the proto/ folder of the
// source tree it was built from, whose path is compiled in.
#pragma once

#include <filesystem>
#include <optional>

namespace peridyn {

// PREFIX/share/peridyn for an executable in PREFIX/bin, if that folder exists.
std::optional<std::filesystem::path> installed_share_dir();

// The study's case files (<name>.json), the first of:
//   1. installed_share_dir()/cases, when it exists (an installed tree);
//   2. the source tree's proto/cases (a build tree), even when it does not exist,
//      so that the error that follows names it.
std::filesystem::path default_cases_dir();

}  // namespace peridyn
