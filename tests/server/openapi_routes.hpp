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

// The property names of one schema of components/schemas (its `properties:`
// block, one property a line), empty when the schema is not there.
inline std::vector<std::string> openapi_schema_properties(const std::string& schema) {
    std::ifstream in(std::filesystem::path(PERIDYN_PROTO_DIR) / "openapi.yaml");
    std::vector<std::string> out;
    std::string line;
    const std::regex property_line(R"(^        ([A-Za-z_][A-Za-z0-9_]*):.*$)");
    std::smatch m;
    bool in_schema = false, in_properties = false;
    while (std::getline(in, line)) {
        if (line == "    " + schema + ":") {
            in_schema = true;
            continue;
        }
        if (!in_schema) continue;
        if (line.rfind("    ", 0) == 0 && line.size() > 4 && line[4] != ' ') break;  // the next schema
        if (line == "      properties:") {
            in_properties = true;
            continue;
        }
        if (in_properties && line.rfind("      ", 0) == 0 && line.size() > 6 && line[6] != ' ') in_properties = false;
        if (in_properties && std::regex_match(line, m, property_line)) out.push_back(m[1]);
    }
    return out;
}

}  // namespace peridyn::test
