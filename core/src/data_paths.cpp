#include "peridyn/data_paths.hpp"

#include <system_error>

namespace peridyn {

namespace fs = std::filesystem;

std::optional<fs::path> installed_share_dir() {
    std::error_code ec;
    // The executable's own file, not argv[0]: right whatever the working directory or PATH.
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (ec || exe.empty()) return std::nullopt;
    const fs::path share = exe.parent_path().parent_path() / "share" / "peridyn";
    if (!fs::is_directory(share, ec)) return std::nullopt;
    return share;
}

fs::path default_cases_dir() {
    if (auto share = installed_share_dir()) {
        std::error_code ec;
        if (fs::is_directory(*share / "cases", ec)) return *share / "cases";
    }
    return fs::path(PERIDYN_SOURCE_PROTO_DIR) / "cases";
}

}  // namespace peridyn
