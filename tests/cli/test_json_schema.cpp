// peridyn::validate_json on small hand-written schemas: one test per keyword,
// then $ref chains and both kinds of oneOf.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

#include "peridyn/json_schema.hpp"

namespace {

using nlohmann::json;
using peridyn::validate_json;

// "path: message" for each error, in order.
std::vector<std::string> errors(const json& schema, const json& instance) {
    std::vector<std::string> v;
    for (const auto& e : validate_json(schema, instance)) v.push_back(e.path + ": " + e.message);
    return v;
}

std::vector<std::string> paths(const json& schema, const json& instance) {
    std::vector<std::string> v;
    for (const auto& e : validate_json(schema, instance)) v.push_back(e.path);
    return v;
}

bool valid(const json& schema, const json& instance) {
    return validate_json(schema, instance).empty();
}

using Paths = std::vector<std::string>;

TEST(JsonSchemaType, EachTypeAcceptsItsOwnAndRejectsOthers) {
    const json samples = {{"object", json::object()}, {"array", json::array()}, {"string", "s"},
                          {"boolean", true},          {"null", nullptr},        {"number", 1.5}};
    for (const auto& [type, good] : samples.items()) {
        const json schema = {{"type", type}};
        EXPECT_TRUE(valid(schema, good)) << type;
        for (const auto& [other, bad] : samples.items()) {
            if (other != type) {
                EXPECT_FALSE(valid(schema, bad)) << type << " accepted " << bad.dump();
            }
        }
    }
    EXPECT_EQ(errors({{"type", "object"}}, 3), (Paths{": must be an object, got integer 3"}));
}

TEST(JsonSchemaType, IntegerAcceptsWholeFloatsOnly) {
    const json schema = {{"type", "integer"}};
    EXPECT_TRUE(valid(schema, 3));
    EXPECT_TRUE(valid(schema, -3));
    EXPECT_TRUE(valid(schema, 3.0));
    EXPECT_FALSE(valid(schema, 3.5));
    EXPECT_FALSE(valid(schema, "3"));
    EXPECT_FALSE(valid(schema, true));
    // Any number with a zero fractional part (Core 2020-12, 4.2.1), however large; a bound
    // is what keeps it within what a reader converts.
    EXPECT_TRUE(valid(schema, 1e300));
    EXPECT_FALSE(valid({{"type", "integer"}, {"maximum", 1000}}, 1e300));
    EXPECT_TRUE(valid({{"type", "number"}}, 3)) << "an integer is a number";
}

TEST(JsonSchemaType, WrongTypeStopsTheOtherKeywords) {
    const json schema = {{"type", "string"}, {"minLength", 3}};
    EXPECT_EQ(paths(schema, 12), (Paths{""}));
}

TEST(JsonSchemaConst, ComparesValues) {
    const json schema = {{"const", 1}};
    EXPECT_TRUE(valid(schema, 1));
    EXPECT_TRUE(valid(schema, 1.0));
    EXPECT_EQ(errors(schema, 2), (Paths{": must be 1, got 2"}));
    EXPECT_FALSE(valid({{"const", "pmb"}}, "lps"));
}

TEST(JsonSchemaEnum, ListsTheOptions) {
    const json schema = {{"enum", {"x", "y", "z"}}};
    EXPECT_TRUE(valid(schema, "y"));
    EXPECT_EQ(errors(schema, "w"), (Paths{": must be one of \"x\", \"y\", \"z\", got \"w\""}));
    EXPECT_FALSE(valid(schema, 1));
}

TEST(JsonSchemaNumber, Bounds) {
    EXPECT_TRUE(valid({{"minimum", 0}}, 0));
    EXPECT_FALSE(valid({{"minimum", 0}}, -0.1));
    EXPECT_FALSE(valid({{"exclusiveMinimum", 0}}, 0));
    EXPECT_TRUE(valid({{"exclusiveMinimum", 0}}, 1e-300));
    EXPECT_TRUE(valid({{"maximum", 10}}, 10));
    EXPECT_FALSE(valid({{"maximum", 10}}, 10.5));
    EXPECT_FALSE(valid({{"exclusiveMaximum", 1}}, 1));
    EXPECT_TRUE(valid({{"exclusiveMaximum", 1}}, 0.999));
    EXPECT_EQ(errors({{"type", "number"}, {"exclusiveMinimum", 0}}, -1),
              (Paths{": must be > 0, got -1"}));
    EXPECT_EQ(errors({{"maximum", 1e13}}, 1e14),
              (Paths{": must be <= 1e+13, got 100000000000000.0"}));
}

TEST(JsonSchemaNumber, NonFiniteIsRejected) {
    // JSON text cannot hold inf, but a document built in code can.
    EXPECT_EQ(errors({{"type", "number"}}, json(INFINITY)), (Paths{": must be a finite number"}));
    EXPECT_FALSE(valid({{"type", "number"}, {"maximum", 1}}, json(-INFINITY)));
    EXPECT_FALSE(valid({{"type", "number"}}, json(NAN)));
}

TEST(JsonSchemaNumber, BoundsCompareExactlyAcrossRepresentations) {
    // 2^53 + 1 is no double: compared as doubles it would equal the bound.
    EXPECT_FALSE(valid({{"maximum", 9007199254740992.0}}, std::int64_t{9007199254740993}));
    EXPECT_TRUE(valid({{"maximum", 9007199254740992.0}}, std::int64_t{9007199254740992}));
    EXPECT_FALSE(valid({{"exclusiveMinimum", std::uint64_t{18446744073709551615u}}},
                       std::uint64_t{18446744073709551615u}));
    EXPECT_TRUE(valid({{"exclusiveMinimum", std::uint64_t{18446744073709551615u}}},
                      18446744073709551616.0));
    EXPECT_TRUE(valid({{"minimum", -1}}, -1.0));
}

TEST(JsonSchemaString, LengthAndPattern) {
    EXPECT_FALSE(valid({{"minLength", 1}}, ""));
    EXPECT_TRUE(valid({{"minLength", 1}}, "a"));
    EXPECT_EQ(errors({{"maxLength", 3}}, "abcd"),
              (Paths{": must have at most 3 characters, got 4"}));
    const json pattern = {{"pattern", "^[a-z]+$"}};
    EXPECT_TRUE(valid(pattern, "abc"));
    EXPECT_FALSE(valid(pattern, "ab c"));
    EXPECT_TRUE(valid({{"pattern", "b"}}, "abc")) << "a pattern matches anywhere unless anchored";
    // ECMA-262's $ matches at the end of the input only, not before a final newline.
    EXPECT_FALSE(valid(pattern, "abc\n"));
}

TEST(JsonSchemaString, LengthCountsCodePointsNotBytes) {
    // "é" is 2 bytes in UTF-8, "中" 3, "😀" 4 (one code point each, Validation 2020-12, 6.3.1).
    EXPECT_TRUE(valid({{"maxLength", 3}}, "é中😀"));
    EXPECT_FALSE(valid({{"maxLength", 2}}, "é中😀"));
    EXPECT_EQ(errors({{"maxLength", 2}}, "é中😀"),
              (Paths{": must have at most 2 characters, got 3"}));
    EXPECT_FALSE(valid({{"minLength", 2}}, "😀"));
    EXPECT_TRUE(valid({{"minLength", 2}}, "e\u0301"))
        << "a combining mark is a code point of its own";
}

TEST(JsonSchemaString, PatternMatchesPerCodePoint) {
    EXPECT_TRUE(valid({{"pattern", "^.{3}$"}}, "é中😀"));
    EXPECT_TRUE(valid({{"pattern", "^[^a]$"}}, "😀"));
    EXPECT_TRUE(valid({{"pattern", "^[é-ë]+$"}}, "éêë"));
    EXPECT_FALSE(valid({{"pattern", "^[A-Za-z]+$"}}, "café"));
}

TEST(JsonSchemaString, PatternHoldsOnLongStrings) {
    // Long enough to overflow the stack of a matcher that recurses per character.
    const std::string long_name(1000000, 'a');
    EXPECT_TRUE(valid({{"pattern", "^[a-z]+$"}}, long_name));
    EXPECT_FALSE(valid({{"pattern", "^[a-z]+$"}}, long_name + "!"));
    EXPECT_FALSE(valid({{"propertyNames", {{"pattern", "^[a-z]{0,63}$"}}}}, {{long_name, 1}}));
}

TEST(JsonSchemaString, MessagesQuoteWholeCodePoints) {
    // The quoted value is cut short; the message must stay valid UTF-8 to be sent as JSON.
    std::string name;
    for (int i = 0; i < 60; ++i) name += "中";
    for (const char* prefix : {"", "a", "ab"}) {
        const auto e = errors({{"pattern", "^[a-z]+$"}}, std::string(prefix) + name);
        ASSERT_EQ(e.size(), 1u);
        EXPECT_NE(e[0].find("..."), std::string::npos) << e[0];
        EXPECT_NO_THROW((void)json(e[0]).dump()) << "not valid UTF-8: " << e[0];
    }
}

TEST(JsonSchemaArray, ItemsAndCounts) {
    const json schema = {
        {"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 2}, {"maxItems", 3}};
    EXPECT_TRUE(valid(schema, {1, 2}));
    EXPECT_EQ(paths(schema, {1}), (Paths{""}));
    EXPECT_EQ(paths(schema, {1, 2, 3, 4}), (Paths{""}));
    EXPECT_EQ(paths(schema, json::parse(R"([1, "two", 3])")), (Paths{"/1"}));
    // An oversized array is not descended into: one error, not one per bad item.
    EXPECT_EQ(paths(schema, json::parse(R"(["a", "b", "c", "d"])")), (Paths{""}));
}

TEST(JsonSchemaObject, RequiredReportsTheMissingChild) {
    const json schema = {{"type", "object"}, {"required", {"a", "b"}}};
    EXPECT_TRUE(valid(schema, {{"a", 1}, {"b", 2}}));
    EXPECT_EQ(errors(schema, {{"a", 1}}), (Paths{"/b: is required"}));
    EXPECT_EQ(paths(schema, json::object()), (Paths{"/a", "/b"}));
}

TEST(JsonSchemaObject, PropertiesAreCheckedAtTheirPaths) {
    const json schema = {
        {"properties",
         {{"E", {{"type", "number"}}}, {"inner", {{"properties", {{"n", {{"minimum", 1}}}}}}}}}};
    EXPECT_TRUE(valid(schema, {{"E", 1}, {"other", "anything"}}))
        << "additional properties are allowed by default";
    EXPECT_EQ(paths(schema, {{"E", "x"}, {"inner", {{"n", 0}}}}), (Paths{"/E", "/inner/n"}));
}

TEST(JsonSchemaObject, AdditionalPropertiesFalseNamesTheKnownFields) {
    const json schema = {{"properties", {{"a", json::object()}, {"b", json::object()}}},
                         {"additionalProperties", false}};
    EXPECT_EQ(errors(schema, {{"a", 1}, {"c", 2}}),
              (Paths{"/c: is not a known field (expected one of: a, b)"}));
}

TEST(JsonSchemaObject, AdditionalPropertiesSchemaAppliesToTheRest) {
    const json schema = {{"properties", {{"a", {{"type", "string"}}}}},
                         {"additionalProperties", {{"type", "number"}}}};
    EXPECT_TRUE(valid(schema, {{"a", "s"}, {"b", 1}}));
    EXPECT_EQ(paths(schema, {{"a", "s"}, {"b", "t"}}), (Paths{"/b"}));
}

TEST(JsonSchemaObject, PropertyNamesAndMaxProperties) {
    const json schema = {{"propertyNames", {{"pattern", "^[a-z]+$"}}}, {"maxProperties", 2}};
    EXPECT_TRUE(valid(schema, {{"ab", 1}}));
    const auto e = errors(schema, {{"Ab", 1}});
    ASSERT_EQ(e.size(), 1u);
    EXPECT_EQ(e[0].rfind("/Ab: name must match", 0), 0u) << e[0];
    EXPECT_EQ(errors(schema, {{"a", 1}, {"b", 2}, {"c", 3}}),
              (Paths{": must have at most 2 entries, got 3"}));
}

TEST(JsonSchemaObject, PathsEscapeSlashAndTilde) {
    const json schema = {{"additionalProperties", false}};
    EXPECT_EQ(paths(schema, {{"a/b", 1}, {"c~d", 2}}), (Paths{"/a~1b", "/c~0d"}));
}

TEST(JsonSchemaBoolean, FalseSchemaRejectsEverything) {
    const json schema = {{"properties", {{"never", false}, {"always", true}}}};
    EXPECT_TRUE(valid(schema, {{"always", 1}}));
    EXPECT_EQ(paths(schema, {{"never", 1}}), (Paths{"/never"}));
}

TEST(JsonSchemaRef, NestedReferencesResolveThroughDefs) {
    const json schema = json::parse(R"({
      "type": "object",
      "properties": {"where": {"$ref": "#/$defs/point"}, "list": {"type": "array", "items": {"$ref": "#/$defs/point"}}},
      "$defs": {
        "point": {"type": "object", "required": ["at"], "properties": {"at": {"$ref": "#/$defs/vec3"}}},
        "vec3": {"type": "array", "items": {"$ref": "#/$defs/coordinate"}, "minItems": 3, "maxItems": 3},
        "coordinate": {"type": "number", "minimum": -1, "maximum": 1}
      }
    })");
    EXPECT_TRUE(valid(schema, json::parse(R"({"where": {"at": [0, 0.5, -1]}})")));
    EXPECT_EQ(paths(schema, json::parse(R"({"where": {"at": [0, 2, 0]}})")),
              (Paths{"/where/at/1"}));
    EXPECT_EQ(paths(schema, json::parse(R"({"list": [{"at": [0, 0, 0]}, {}]})")),
              (Paths{"/list/1/at"}));
    EXPECT_EQ(paths(schema, json::parse(R"({"where": {"at": [0, 0]}})")), (Paths{"/where/at"}));
}

// Branches that pin "kind" with const: the instance's kind picks the branch whose errors are
// reported.
const json discriminated = json::parse(R"({
  "$defs": {
    "circle": {"type": "object", "additionalProperties": false, "required": ["kind", "radius"],
               "properties": {"kind": {"const": "circle"}, "radius": {"type": "number", "exclusiveMinimum": 0}}}
  },
  "oneOf": [
    {"$ref": "#/$defs/circle"},
    {"type": "object", "additionalProperties": false, "required": ["kind", "width", "height"],
     "properties": {"kind": {"const": "rect"}, "width": {"type": "number"}, "height": {"type": "number"}}}
  ]
})");

TEST(JsonSchemaOneOf, DiscriminatedPicksTheNamedBranch) {
    EXPECT_TRUE(valid(discriminated, {{"kind", "circle"}, {"radius", 1}}));
    EXPECT_TRUE(valid(discriminated, {{"kind", "rect"}, {"width", 1}, {"height", 2}}));
    // A rect missing its height: the rect branch's error only, nothing about radius.
    EXPECT_EQ(errors(discriminated, {{"kind", "rect"}, {"width", 1}}),
              (Paths{"/height: is required"}));
    // A circle (branch reached through $ref) with a bad radius and a rect field.
    EXPECT_EQ(paths(discriminated, {{"kind", "circle"}, {"radius", -1}, {"width", 1}}),
              (Paths{"/radius", "/width"}));
}

TEST(JsonSchemaOneOf, DiscriminatedReportsAMissingOrUnknownDiscriminator) {
    EXPECT_EQ(errors(discriminated, {{"radius", 1}}),
              (Paths{"/kind: is required (one of \"circle\", \"rect\")"}));
    EXPECT_EQ(errors(discriminated, {{"kind", "oval"}}),
              (Paths{"/kind: must be one of \"circle\", \"rect\", got \"oval\""}));
    EXPECT_EQ(errors(discriminated, "circle"), (Paths{": must be an object, got string"}));
}

// A const alone does not make a discriminator: the shortcut must give the verdict that
// trying every branch gives.
TEST(JsonSchemaOneOf, ConstThatIsNotRequiredIsNoDiscriminator) {
    const json schema = json::parse(R"({"oneOf": [
      {"type": "object", "required": ["a"], "properties": {"kind": {"const": "a"}}},
      {"type": "object", "required": ["b"], "properties": {"kind": {"const": "b"}}}
    ]})");
    EXPECT_TRUE(valid(schema, {{"a", 1}})) << "no kind: the first branch matches";
    EXPECT_FALSE(valid(schema, {{"a", 1}, {"b", 1}}));
}

TEST(JsonSchemaOneOf, BranchesPinningTheSameConstBothMatch) {
    const json schema = json::parse(R"({"oneOf": [
      {"type": "object", "required": ["k"], "properties": {"k": {"const": 1}}},
      {"type": "object", "required": ["k"], "properties": {"k": {"const": 1}, "x": {"type": "string"}}}
    ]})");
    EXPECT_EQ(errors(schema, {{"k", 1}}), (Paths{": matches more than one alternative"}));
    EXPECT_TRUE(valid(schema, {{"k", 1}, {"x", 2}})) << "only the first branch matches";
}

TEST(JsonSchemaOneOf, BranchWithoutObjectTypeMatchesNonObjects) {
    const json schema = json::parse(R"({"oneOf": [
      {"required": ["k"], "properties": {"k": {"const": "a"}}},
      {"type": "object", "required": ["k"], "properties": {"k": {"const": "b"}}}
    ]})");
    EXPECT_TRUE(valid(schema, "s")) << "required and properties do not apply to a string";
    EXPECT_TRUE(valid(schema, {{"k", "b"}}));
    EXPECT_FALSE(valid(schema, {{"k", "c"}}));
}

TEST(JsonSchemaOneOf, NonDiscriminatedNeedsExactlyOneMatch) {
    const json schema = json::parse(R"({"oneOf": [
      {"type": "number", "minimum": 0},
      {"type": "number", "maximum": 10},
      {"type": "string"}
    ]})");
    EXPECT_TRUE(valid(schema, -5));  // second only
    EXPECT_TRUE(valid(schema, 20));  // first only
    EXPECT_TRUE(valid(schema, "s"));
    EXPECT_EQ(errors(schema, 5), (Paths{": matches more than one alternative"}));
    // No branch matches: the first branch's errors are reported.
    EXPECT_EQ(errors(schema, true), (Paths{": must be a number, got boolean true"}));
}

TEST(JsonSchemaOneOf, NonDiscriminatedObjectsWithoutConst) {
    const json schema = json::parse(R"({"properties": {"thing": {"oneOf": [
      {"type": "object", "required": ["a"], "additionalProperties": false, "properties": {"a": {"type": "integer"}}},
      {"type": "object", "required": ["b"], "additionalProperties": false, "properties": {"b": {"type": "string"}}}
    ]}}})");
    EXPECT_TRUE(valid(schema, json::parse(R"({"thing": {"a": 1}})")));
    EXPECT_TRUE(valid(schema, json::parse(R"({"thing": {"b": "x"}})")));
    EXPECT_FALSE(valid(schema, json::parse(R"({"thing": {"a": 1, "b": "x"}})")));
    EXPECT_FALSE(valid(schema, json::parse(R"({"thing": {}})")));
    for (const auto& p : paths(schema, json::parse(R"({"thing": {"a": "one"}})")))
        EXPECT_EQ(p.rfind("/thing", 0), 0u) << p;
}

TEST(JsonSchemaKeywords, UnsupportedOnesAreNamedWithTheirPaths) {
    const json schema = json::parse(R"({
      "$schema": "https://json-schema.org/draft/2020-12/schema", "title": "t", "description": "d",
      "type": "object",
      "properties": {
        "a": {"anyOf": [{"type": "string"}], "default": "x"},
        "b": {"type": ["string", "null"], "format": "email"},
        "c": {"items": {"uniqueItems": true}, "additionalProperties": {"not": {}}},
        "d": {"oneOf": [{"minimum": 0}, {"multipleOf": 2}]}
      },
      "$defs": {"x": {"if": {}, "then": {}}, "y": {"$ref": "other.json#/z"}}
    })");
    EXPECT_EQ(peridyn::unsupported_keywords(schema),
              (Paths{"/$defs/x/if", "/$defs/x/then", "/$defs/y/$ref", "/properties/a/anyOf",
                     "/properties/b/type", "/properties/c/additionalProperties/not",
                     "/properties/c/items/uniqueItems", "/properties/d/oneOf/1/multipleOf"}));
    EXPECT_TRUE(peridyn::unsupported_keywords(discriminated).empty());
}

TEST(JsonSchemaAll, ErrorsAreCollectedNotStoppedAtTheFirst) {
    const json schema =
        json::parse(R"({"type": "object", "required": ["x"], "additionalProperties": false,
      "properties": {"a": {"minimum": 0}, "b": {"enum": [1, 2]}}})");
    EXPECT_EQ(paths(schema, json::parse(R"({"a": -1, "b": 3, "c": 0})")),
              (Paths{"/x", "/a", "/b", "/c"}));
}

}  // namespace
