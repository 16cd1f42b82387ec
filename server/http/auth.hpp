// Bearer tokens: 32 random bytes shown once as hex, stored only as SHA-256.
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "store/store.hpp"

namespace peridyn::server {

std::string generate_token();
std::string sha256_hex(std::string_view data);

// The token of an `Authorization: Bearer <token>` header value, if well formed.
std::optional<std::string> bearer_token(std::string_view authorization);

class Authenticator {
public:
    explicit Authenticator(Store& store) : store_(store) {}
    std::optional<User> authenticate(std::string_view token) const;
    // The user of the (unrevoked) token with this SHA-256.
    std::optional<User> authenticate_sha256(const std::string& token_sha256) const;

private:
    Store& store_;
};

}  // namespace peridyn::server
