// The MPI ranks a case asks for, as a job records them (NewJob::ranks), read
// alike by the API's submissions and the study service's members.
#pragma once

#include <algorithm>

#include <nlohmann/json.hpp>

namespace peridyn::server {

// A validated case's /parallel/ranks (1 when absent).
inline int case_ranks(const nlohmann::json& document) {
    if (!document.is_object()) return 1;
    auto parallel = document.find("parallel");
    if (parallel == document.end() || !parallel->is_object()) return 1;
    auto ranks = parallel->find("ranks");
    return ranks != parallel->end() && ranks->is_number_integer() ? std::max(1, ranks->get<int>())
                                                                  : 1;
}

}  // namespace peridyn::server
