// The routes proto/openapi.yaml describes, read from its `paths:` block, for
// the tests that hold the server's routes and that file to each other.
#pragma once

#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <vector>

namespace peridyn::test {

struct DescribedRoute {
    std::string method, path;  // method lower-case as in the file; path with {id} patterns
};

inline std::vector<DescribedRoute> openapi_routes() {
    std::ifstream in(std::filesystem::path(PERIDYN_PROTO_DIR) / "openapi.yaml");
    std::vector<DescribedRoute> out;
    std::string line, path;
    bool in_paths = false;
    const std::regex path_line(R"(^  (/[^:]*):\s*$)"), method_line(R"(^    (get|post|put|patch|delete):\s*$)");
    std::smatch m;
    while (std::getline(in, line)) {
        if (line.rfind("paths:", 0) == 0) {
            in_paths = true;
            continue;
        }
        if (in_paths && !line.empty() && line[0] != ' ' && line[0] != '#') in_paths = false;
        if (!in_paths) continue;
        if (std::regex_match(line, m, path_line)) path = m[1];
        else if (std::regex_match(line, m, method_line)) out.push_back({m[1], path});
    }
    return out;
}

}  // namespace peridyn::test
