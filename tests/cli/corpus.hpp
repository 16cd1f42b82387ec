// The case corpus under proto/examples (and the cases under proto/cases): file
// lists for parameterized tests, and the reading of an invalid-case file.
#pragma once

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

namespace peridyn::corpus {

inline std::filesystem::path proto_dir() { return PERIDYN_PROTO_DIR; }

// Every *.json file of a folder of proto/, sorted so test names are stable.
inline std::vector<std::filesystem::path> json_files(const std::string& folder) {
    std::vector<std::filesystem::path> files;
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator(proto_dir() / folder, ec))
        if (e.is_regular_file() && e.path().extension() == ".json") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    return files;
}

inline std::string read_text(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream os;
    os << in.rdbuf();
    return os.str();
}

// A file of proto/examples/invalid: the document and the error it must produce.
struct InvalidCase {
    std::string document_text;  // verbatim: "case" serialized, or "case_text" as given
    bool has_document_value = false;
    nlohmann::json document;  // when the document is a JSON value
    std::string expect_path;
    std::string expect_message;  // empty: any message
};

inline InvalidCase read_invalid_case(const std::filesystem::path& p) {
    const auto j = nlohmann::json::parse(read_text(p));
    InvalidCase c;
    c.expect_path = j.at("expect_error_path").get<std::string>();
    c.expect_message = j.value("expect_message_contains", "");
    if (j.contains("case_text")) {
        c.document_text = j["case_text"].get<std::string>();
    } else {
        c.document = j.at("case");
        c.has_document_value = true;
        c.document_text = c.document.dump(1);
    }
    return c;
}

// A gtest parameter name from a file name: "material-E-negative.json" -> "material_E_negative".
inline std::string test_name(const std::filesystem::path& p) {
    std::string s = p.stem().string();
    for (char& ch : s)
        if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
    return s;
}

// A scratch directory for the test program, removed at exit.
inline const std::filesystem::path& scratch_dir() {
    struct Dir {
        std::filesystem::path path;
        Dir() {
            path = std::filesystem::temp_directory_path() /
                   ("peridyn-corpus-" + std::to_string(::getpid()));
            std::filesystem::create_directories(path);
        }
        ~Dir() {
            std::error_code ec;
            std::filesystem::remove_all(path, ec);
        }
    };
    static const Dir dir;
    return dir.path;
}

inline std::filesystem::path write_scratch(const std::string& name, const std::string& text) {
    const auto p = scratch_dir() / name;
    std::ofstream(p, std::ios::binary) << text;
    return p;
}

}  // namespace peridyn::corpus
