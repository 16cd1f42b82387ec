// libFuzzer target: bytes -> Beast's HTTP request parser (with the server's header
// and body limits) -> the server's own request-target handling: percent-decoding,
// query parsing, the log redaction, route matching on the routes of
// proto/openapi.yaml, id parameters, and static files from a throwaway web folder.
// None of them may crash or throw anything but ProblemError, and no static answer may
// carry a file from outside the web folder.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <regex>
#include <string>

#include <unistd.h>

#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/http.hpp>

#include "http/router.hpp"
#include "http/static_files.hpp"

namespace fs = std::filesystem;
namespace http = boost::beast::http;
using namespace peridyn::server;

namespace {

constexpr const char* kSecret = "OUTSIDE-THE-WEB-FOLDER";

struct World {
    fs::path dir;
    Router router;
    std::unique_ptr<StaticFiles> files;
};

World& world() {
    static World w = [] {
        World w;
        // run.sh points PERIDYN_FUZZ_TMP into its output folder and empties it before each run.
        const char* tmp = std::getenv("PERIDYN_FUZZ_TMP");
        w.dir = (tmp ? fs::path(tmp) : fs::temp_directory_path()) / ("peridyn-fuzz-http-" + std::to_string(::getpid()));
        fs::create_directories(w.dir / "web" / "sub");
        std::ofstream(w.dir / "web" / "index.html") << "index";
        std::ofstream(w.dir / "web" / "sub" / "app.js") << "app";
        std::ofstream(w.dir / "secret.txt") << kSecret;
        std::ofstream(w.dir / "web-secret.txt") << kSecret;  // a sibling sharing the root's prefix
        std::error_code ec;
        fs::create_symlink(w.dir / "secret.txt", w.dir / "web" / "link.txt", ec);
        w.files = std::make_unique<StaticFiles>((w.dir / "web").string());

        // The routes of the wire contract, with handlers that only read their parameters.
        const char* proto = std::getenv("PERIDYN_PROTO_DIR");
        std::ifstream in(fs::path(proto ? proto : "proto") / "openapi.yaml");
        std::regex path_line(R"(^  (/[^:]*):\s*$)"), method_line(R"(^    (get|post|put|patch|delete):\s*$)");
        std::string line, path;
        std::smatch m;
        while (std::getline(in, line)) {
            if (std::regex_match(line, m, path_line)) path = m[1];
            else if (std::regex_match(line, m, method_line) && !path.empty())
            {
                std::string verb = m[1];
                for (auto& c : verb) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
                w.router.add(http::string_to_verb(verb), path, Access::user, [](RequestContext&) -> Reply { return Response{}; });
            }
        }
        if (w.router.routes().empty()) {
            std::fprintf(stderr, "no routes: set PERIDYN_PROTO_DIR to the proto folder\n");
            std::abort();
        }
        return w;
    }();
    return w;
}

void handle(const Request& request) {
    auto& w = world();
    std::string_view target = request.target();
    (void)loggable_target(target);
    if (target.empty() || target.front() != '/') return;
    auto question = target.find('?');
    auto raw_path = target.substr(0, question);
    auto raw_query = question == std::string_view::npos ? std::string_view() : target.substr(question + 1);
    auto path = percent_decode(raw_path, false);
    auto query = parse_query(raw_query);
    if (!path || !query) return;
    RequestContext ctx{request, *path, std::move(*query), {}, std::nullopt, {}, false};
    (void)ctx.query_value("limit");
    auto match = w.router.match(request.method(), *path);
    if (match.route) {
        ctx.params = match.params;
        for (const auto& [name, value] : ctx.params) {
            try {
                (void)id_param(ctx, name);
            } catch (const ProblemError& e) {
                if (e.status != http::status::not_found) std::abort();
            }
        }
        return;
    }
    auto res = w.files->serve(raw_path);
    if (res.body().find(kSecret) != std::string::npos) {
        std::fprintf(stderr, "static files served a file from outside the web folder for %.*s\n",
                     static_cast<int>(raw_path.size()), raw_path.data());
        std::abort();
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    http::request_parser<http::string_body> parser;
    parser.header_limit(16 * 1024);
    parser.body_limit(1 << 20);
    parser.eager(true);
    boost::beast::error_code ec;
    std::size_t used = 0;
    while (used < size && !parser.is_done()) {
        auto n = parser.put(boost::asio::buffer(data + used, size - used), ec);
        if (ec == http::error::need_more) {
            // Beast wants the rest of a header line or chunk: nothing more will come.
            ec = {};
            parser.put_eof(ec);
            break;
        }
        if (ec) return 0;
        if (n == 0) break;
        used += n;
    }
    if (!parser.is_done()) return 0;
    try {
        handle(parser.get());
    } catch (const std::exception& e) {
        std::fprintf(stderr, "request handling threw: %s\n", e.what());
        std::abort();
    }
    return 0;
}
