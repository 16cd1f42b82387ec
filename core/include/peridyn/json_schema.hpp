// A JSON Schema (draft 2020-12) validator for the subset the project's schemas
// use: type, const, enum, properties, required, additionalProperties,
// propertyNames, maxProperties, items, minItems, maxItems, minimum, maximum,
// exclusiveMinimum, exclusiveMaximum, minLength, maxLength, pattern, oneOf,
// $ref to local $defs. A oneOf whose branches pin a discriminator with const
// reports the errors of the branch the instance names.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace peridyn {

struct SchemaError {
    std::string path;
    std::string message;
};

std::vector<SchemaError> validate_json(const nlohmann::json& schema, const nlohmann::json& instance);

}  // namespace peridyn
