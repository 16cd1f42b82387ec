// Files of the web page, from --web DIR at "/". Paths that climb out of the
// folder, in plain or encoded form, are refused before touching the disk.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "http/problem.hpp"

namespace peridyn::server {

class StaticFiles {
public:
    explicit StaticFiles(const std::string& root);  // empty: serves nothing
    // raw_path: the request target's path exactly as received (still encoded).
    Response serve(std::string_view raw_path) const;
    bool enabled() const { return !root_.empty(); }

private:
    std::filesystem::path root_;
};

std::string content_type_for(const std::filesystem::path& file);

}  // namespace peridyn::server
