// Responses: JSON bodies and RFC 9457 problem details
// ({"type","title","status","detail","errors":[{"path","message"}]}).
#pragma once

#include <boost/beast/http.hpp>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace peridyn::server {

namespace http = boost::beast::http;
using Response = http::response<http::string_body>;

struct FieldError {
    std::string path;  // JSON Pointer into the request body, or the parameter's name
    std::string message;
    std::optional<std::int64_t> member =
        std::nullopt;  // a study member's index: path is into its case
};

Response json_response(http::status status, const nlohmann::json& body);
// The text json_response sends.
std::string json_text(const nlohmann::json& body);
Response text_response(http::status status, std::string body, std::string content_type);
Response problem(http::status status, std::string detail, std::vector<FieldError> errors = {});

// Thrown by handlers; the dispatcher turns it into a problem response.
struct ProblemError {
    ProblemError(http::status s, std::string d, std::vector<FieldError> e = {})
        : status(s), detail(std::move(d)), errors(std::move(e)) {}
    http::status status;
    std::string detail;
    std::vector<FieldError> errors;
};

}  // namespace peridyn::server
