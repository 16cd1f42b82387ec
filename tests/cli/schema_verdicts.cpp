// The case schema's verdict on each of a list of documents, for comparison with a
// reference JSON Schema implementation (schema_reference.py).
//
//   peridyn_schema_verdicts DOCUMENTS.json
//
// DOCUMENTS.json is an array of {"id": ..., "text": "<document as JSON text>", "load": bool}.
// Each text is parsed as the case readers parse it, then checked by the schema step alone
// (peridyn::validate_json on peridyn::case_schema()); with "load", also by the whole case
// loader (schema and semantic checks). Prints one JSON object:
//   {"unsupported_keywords": [...], "results": [{"id", "held", "parse_error"?, "schema_errors",
//    "exception"?, "loader_errors"?}, ...]}
// where "held" is false for a text nlohmann::json cannot hold (1e400, a lone surrogate).
#include <fstream>
#include <iostream>
#include <sstream>

#include "peridyn/case.hpp"
#include "peridyn/json_schema.hpp"

namespace {

using nlohmann::json;

json error_list(const auto& errors) {
    json out = json::array();
    for (const auto& e : errors) out.push_back({{"path", e.path}, {"message", e.message}});
    return out;
}

json verdict(const json& item) {
    json r = {{"id", item.at("id")}};
    json document;
    try {
        document = json::parse(item.at("text").get<std::string>());
    } catch (const json::exception& e) {  // parse_error, or out_of_range for 1e400
        r["held"] = false;
        r["parse_error"] = e.what();
        return r;
    }
    r["held"] = true;
    try {
        r["schema_errors"] = error_list(peridyn::validate_json(peridyn::case_schema(), document));
    } catch (const std::exception& e) {
        r["exception"] = e.what();
        return r;
    }
    if (item.value("load", false))
        r["loader_errors"] = error_list(peridyn::load_case(document).errors);
    return r;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::cerr << "usage: peridyn_schema_verdicts DOCUMENTS.json\n";
        return 64;
    }
    std::ifstream in(argv[1], std::ios::binary);
    if (!in) {
        std::cerr << "cannot open " << argv[1] << "\n";
        return 66;
    }
    const json items = json::parse(in);
    json out = {{"unsupported_keywords", peridyn::unsupported_keywords(peridyn::case_schema())},
                {"results", json::array()}};
    for (const auto& item : items) out["results"].push_back(verdict(item));
    // Messages quote the documents, which need not be valid UTF-8 once cut short.
    std::cout << out.dump(-1, ' ', false, json::error_handler_t::replace) << "\n";
    return 0;
}
