// Where the study tests find the study's cases, and the smoke case.
#pragma once

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

namespace peridyn::test {

inline const std::string study_cases_dir = std::string(PERIDYN_PROTO_DIR) + "/cases";

inline nlohmann::json smoke_document() {
    std::ifstream in(study_cases_dir + "/smoke.json");
    return nlohmann::json::parse(in);
}

}  // namespace peridyn::test
