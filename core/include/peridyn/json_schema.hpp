// A JSON Schema (draft 2020-12) validator for the subset the project's schemas
// use: type, const, enum, properties, required, additionalProperties,
// propertyNames, maxProperties, items, minItems, maxItems, minimum, maximum,
// exclusiveMinimum, exclusiveMaximum, minLength, maxLength, pattern, oneOf,
// $ref to local $defs. A oneOf whose branches pin a discriminator with const
// reports the errors of the branch the instance names. Held to a reference
// implementation by tests/cli/schema_reference.py.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace peridyn {

struct SchemaError {
    std::string path;
    std::string message;
};

std::vector<SchemaError> validate_json(const nlohmann::json& schema,
                                       const nlohmann::json& instance);

// JSON Pointers (into the schema) of the keywords validate_json neither checks nor
// knows as annotations: it would validate as if they were absent.
std::vector<std::string> unsupported_keywords(const nlohmann::json& schema);

}  // namespace peridyn
