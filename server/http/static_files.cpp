#include "http/static_files.hpp"

#include <algorithm>
#include <fstream>
#include <map>
#include <sstream>

#include "http/router.hpp"

namespace peridyn::server {

namespace fs = std::filesystem;

StaticFiles::StaticFiles(const std::string& root) {
    if (root.empty()) return;
    std::error_code ec;
    root_ = fs::weakly_canonical(fs::absolute(root), ec);
    if (ec) root_ = fs::absolute(root);
}

std::string content_type_for(const fs::path& file) {
    static const std::map<std::string, std::string> types = {
        {".html", "text/html; charset=utf-8"},
        {".htm", "text/html; charset=utf-8"},
        {".js", "text/javascript; charset=utf-8"},
        {".mjs", "text/javascript; charset=utf-8"},
        {".css", "text/css; charset=utf-8"},
        {".json", "application/json"},
        {".svg", "image/svg+xml"},
        {".png", "image/png"},
        {".jpg", "image/jpeg"},
        {".jpeg", "image/jpeg"},
        {".gif", "image/gif"},
        {".ico", "image/x-icon"},
        {".wasm", "application/wasm"},
        {".txt", "text/plain; charset=utf-8"},
        {".map", "application/json"},
        {".woff2", "font/woff2"},
        {".vtu", "application/xml"},
        {".csv", "text/csv; charset=utf-8"},
    };
    auto ext = file.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    auto it = types.find(ext);
    return it == types.end() ? "application/octet-stream" : it->second;
}

Response StaticFiles::serve(std::string_view raw_path) const {
    if (root_.empty()) return problem(http::status::not_found, "no web folder is served (--web)");
    auto refuse = [] { return problem(http::status::bad_request, "path not allowed", {{"path", "must stay inside the web folder"}}); };

    // Refuse dot-dot and its encodings, backslashes and NULs outright.
    std::string lowered(raw_path);
    std::transform(lowered.begin(), lowered.end(), lowered.begin(),
                   [](unsigned char c) { return std::tolower(c); });
    if (lowered.find("%2e") != std::string::npos || lowered.find("%2f") != std::string::npos ||
        lowered.find("%5c") != std::string::npos || lowered.find('\\') != std::string::npos) {
        return refuse();
    }
    auto decoded = percent_decode(raw_path, false);
    if (!decoded || decoded->empty() || decoded->front() != '/') return refuse();
    fs::path relative = fs::path(decoded->substr(1)).lexically_normal();
    for (const auto& part : relative) {
        if (part == "..") return refuse();
    }
    fs::path candidate = root_ / relative;
    std::error_code ec;
    if (fs::is_directory(candidate, ec)) candidate /= "index.html";
    auto resolved = fs::weakly_canonical(candidate, ec);
    if (ec) return problem(http::status::not_found, "no such file");
    auto [root_end, ignored] = std::mismatch(root_.begin(), root_.end(), resolved.begin(), resolved.end());
    if (root_end != root_.end()) return refuse();
    if (!fs::is_regular_file(resolved, ec)) return problem(http::status::not_found, "no such file");

    std::ifstream in(resolved, std::ios::binary);
    if (!in) return problem(http::status::not_found, "no such file");
    std::ostringstream body;
    body << in.rdbuf();
    auto res = text_response(http::status::ok, body.str(), content_type_for(resolved));
    res.set(http::field::cache_control, "no-cache");
    res.set("X-Content-Type-Options", "nosniff");
    return res;
}

}  // namespace peridyn::server
