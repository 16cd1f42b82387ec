#include "http/problem.hpp"

namespace peridyn::server {

std::string json_text(const nlohmann::json& body) {
    return body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

Response json_response(http::status status, const nlohmann::json& body) {
    return text_response(status, json_text(body), "application/json");
}

Response text_response(http::status status, std::string body, std::string content_type) {
    Response res{status, 11};
    res.set(http::field::content_type, content_type);
    res.body() = std::move(body);
    res.prepare_payload();
    return res;
}

Response problem(http::status status, std::string detail, std::vector<FieldError> errors) {
    nlohmann::json body = {
        {"type", "about:blank"},
        {"title", std::string(http::obsolete_reason(status))},
        {"status", static_cast<int>(status)},
        {"detail", std::move(detail)},
    };
    auto list = nlohmann::json::array();
    for (auto& e : errors) {
        nlohmann::json item = {{"path", e.path}, {"message", e.message}};
        if (e.member) item["member"] = *e.member;
        list.push_back(std::move(item));
    }
    body["errors"] = std::move(list);
    auto res =
        text_response(status, body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace),
                      "application/problem+json");
    return res;
}

}  // namespace peridyn::server
