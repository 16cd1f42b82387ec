#include "peridyn/json_schema.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <regex>
#include <set>
#include <sstream>

namespace peridyn {
namespace {

using nlohmann::json;

std::string pointer_escape(const std::string& key) {
    std::string out;
    for (char c : key) {
        if (c == '~')
            out += "~0";
        else if (c == '/')
            out += "~1";
        else
            out += c;
    }
    return out;
}

// The value as JSON text, cut to about 60 bytes on a code point boundary so the message
// stays valid UTF-8.
std::string short_value(const json& v) {
    std::string s = v.dump();
    if (s.size() <= 60) return s;
    std::size_t cut = 57;
    while (cut > 0 && (static_cast<unsigned char>(s[cut]) & 0xC0) == 0x80) --cut;
    return s.substr(0, cut) + "...";
}

std::string number_text(double d) {
    std::ostringstream os;
    os << d;
    return os.str();
}

std::string type_name(const json& v) {
    switch (v.type()) {
        case json::value_t::null:
            return "null";
        case json::value_t::boolean:
            return "boolean";
        case json::value_t::number_integer:
        case json::value_t::number_unsigned:
            return "integer";
        case json::value_t::number_float:
            return "number";
        case json::value_t::string:
            return "string";
        case json::value_t::array:
            return "array";
        case json::value_t::object:
            return "object";
        default:
            return "value";
    }
}

// Lengths count Unicode code points (Validation 2020-12, 6.3.1), not UTF-8 bytes.
std::size_t code_point_count(const std::string& s) {
    std::size_t n = 0;
    for (unsigned char c : s) n += (c & 0xC0) != 0x80;
    return n;
}

// The code points of a UTF-8 string, for matching patterns per character; a byte that
// does not start a valid sequence stands for itself.
std::wstring code_points(const std::string& s) {
    static_assert(sizeof(wchar_t) >= 4, "a wchar_t must hold any code point");
    std::wstring out;
    out.reserve(s.size());
    for (std::size_t i = 0; i < s.size();) {
        const auto c = static_cast<unsigned char>(s[i]);
        const std::size_t len = c < 0x80           ? 1
                                : (c >> 5) == 0x6  ? 2
                                : (c >> 4) == 0xE  ? 3
                                : (c >> 3) == 0x1E ? 4
                                                   : 0;
        bool ok = len > 0 && i + len <= s.size();
        std::uint32_t cp = len == 1 ? c : len == 2 ? c & 0x1F : len == 3 ? c & 0x0F : c & 0x07;
        for (std::size_t k = 1; ok && k < len; ++k) {
            const auto d = static_cast<unsigned char>(s[i + k]);
            ok = (d & 0xC0) == 0x80;
            cp = (cp << 6) | (d & 0x3F);
        }
        out += static_cast<wchar_t>(ok ? cp : c);
        i += ok ? len : 1;
    }
    return out;
}

// Numbers compare exactly whatever their representation (an int64 beyond 2^53 against a
// double bound): long double holds every int64, uint64 and double exactly on the
// platforms built for.
long double exact(const json& v) {
    if (v.is_number_unsigned()) return static_cast<long double>(v.get<std::uint64_t>());
    if (v.is_number_integer()) return static_cast<long double>(v.get<std::int64_t>());
    return static_cast<long double>(v.get<double>());
}

bool has_type(const json& v, const std::string& t) {
    if (t == "object") return v.is_object();
    if (t == "array") return v.is_array();
    if (t == "string") return v.is_string();
    if (t == "boolean") return v.is_boolean();
    if (t == "null") return v.is_null();
    if (t == "number") return v.is_number();
    if (t == "integer") {
        // Any number with a zero fractional part, 1.0 and 1e300 included (Core 2020-12, 4.2.1).
        if (v.is_number_integer()) return true;
        if (v.is_number_float()) {
            const double d = v.get<double>();
            return std::isfinite(d) && std::floor(d) == d;
        }
    }
    return false;
}

class Validator {
public:
    explicit Validator(const json& root) : root_(root) {}

    void check(const json& schema, const json& v, const std::string& path,
               std::vector<SchemaError>& out) const {
        if (schema.is_boolean()) {
            if (!schema.get<bool>()) out.push_back({path, "is not allowed here"});
            return;
        }
        if (!schema.is_object()) return;
        if (auto it = schema.find("$ref"); it != schema.end()) {
            check(resolve(it->get<std::string>()), v, path, out);
        }
        if (auto it = schema.find("oneOf"); it != schema.end()) {
            check_one_of(*it, v, path, out);
        }
        if (auto it = schema.find("const"); it != schema.end()) {
            if (v != *it)
                out.push_back({path, "must be " + it->dump() + ", got " + short_value(v)});
        }
        if (auto it = schema.find("enum"); it != schema.end()) {
            bool found = false;
            std::string options;
            for (const auto& e : *it) {
                if (e == v) found = true;
                options += (options.empty() ? "" : ", ") + e.dump();
            }
            if (!found)
                out.push_back({path, "must be one of " + options + ", got " + short_value(v)});
        }
        if (auto it = schema.find("type"); it != schema.end()) {
            const std::string t = it->get<std::string>();
            if (!has_type(v, t)) {
                out.push_back({path, "must be " + article(t) + t + ", got " + type_name(v) +
                                         (v.is_primitive() ? " " + short_value(v) : "")});
                return;  // the remaining keywords assume the type
            }
        }
        if (v.is_number()) check_number(schema, v, path, out);
        if (v.is_string()) check_string(schema, v, path, out);
        if (v.is_array()) check_array(schema, v, path, out);
        if (v.is_object()) check_object(schema, v, path, out);
    }

private:
    static std::string article(const std::string& t) {
        return (t == "object" || t == "array" || t == "integer") ? "an " : "a ";
    }

    // Patterns are ECMA-262 (Validation 2020-12, 6.3.3), matched per code point. libstdc++'s
    // default executor recurses once per matched character and overflows the stack on
    // strings of some 10^4 characters; the polynomial one (no back-references, which no
    // schema here uses) runs in constant stack and linear time.
    const std::wregex& compiled(const std::string& pattern) const {
        auto it = patterns_.find(pattern);
        if (it == patterns_.end()) {
            auto flags = std::regex::ECMAScript;
#ifdef __GLIBCXX__
            flags |= std::regex_constants::__polynomial;
#endif
            it = patterns_.emplace(pattern, std::wregex(code_points(pattern), flags)).first;
        }
        return it->second;
    }

    const json& resolve(const std::string& ref) const {
        // Only local references ("#/$defs/name") are used by the project's schemas.
        if (ref.rfind("#/", 0) != 0) throw std::runtime_error("unsupported $ref " + ref);
        return root_.at(json::json_pointer(ref.substr(1)));
    }

    void check_number(const json& s, const json& v, const std::string& path,
                      std::vector<SchemaError>& out) const {
        if (!std::isfinite(v.get<double>())) {
            out.push_back({path, "must be a finite number"});
            return;
        }
        const long double d = exact(v);
        if (auto it = s.find("exclusiveMinimum"); it != s.end() && !(d > exact(*it)))
            out.push_back(
                {path, "must be > " + number_text(it->get<double>()) + ", got " + short_value(v)});
        if (auto it = s.find("minimum"); it != s.end() && !(d >= exact(*it)))
            out.push_back(
                {path, "must be >= " + number_text(it->get<double>()) + ", got " + short_value(v)});
        if (auto it = s.find("exclusiveMaximum"); it != s.end() && !(d < exact(*it)))
            out.push_back(
                {path, "must be < " + number_text(it->get<double>()) + ", got " + short_value(v)});
        if (auto it = s.find("maximum"); it != s.end() && !(d <= exact(*it)))
            out.push_back(
                {path, "must be <= " + number_text(it->get<double>()) + ", got " + short_value(v)});
    }

    void check_string(const json& s, const json& v, const std::string& path,
                      std::vector<SchemaError>& out) const {
        const auto& str = v.get_ref<const std::string&>();
        const std::size_t length = code_point_count(str);
        if (auto it = s.find("minLength"); it != s.end() && length < it->get<std::size_t>())
            out.push_back({path, "must have at least " + it->dump() +
                                     (it->get<std::size_t>() == 1 ? " character" : " characters")});
        if (auto it = s.find("maxLength"); it != s.end() && length > it->get<std::size_t>())
            out.push_back({path, "must have at most " + it->dump() + " characters, got " +
                                     std::to_string(length)});
        if (auto it = s.find("pattern"); it != s.end()) {
            if (!std::regex_search(code_points(str), compiled(it->get<std::string>())))
                out.push_back(
                    {path, "must match " + it->get<std::string>() + ", got " + short_value(v)});
        }
    }

    void check_array(const json& s, const json& v, const std::string& path,
                     std::vector<SchemaError>& out) const {
        if (auto it = s.find("minItems"); it != s.end() && v.size() < it->get<std::size_t>())
            out.push_back({path, "must have at least " + it->dump() + " items, got " +
                                     std::to_string(v.size())});
        if (auto it = s.find("maxItems"); it != s.end() && v.size() > it->get<std::size_t>()) {
            out.push_back({path, "must have at most " + it->dump() + " items, got " +
                                     std::to_string(v.size())});
            return;  // don't descend into an oversized array
        }
        if (auto it = s.find("items"); it != s.end()) {
            for (std::size_t i = 0; i < v.size(); ++i)
                check(*it, v[i], path + "/" + std::to_string(i), out);
        }
    }

    void check_object(const json& s, const json& v, const std::string& path,
                      std::vector<SchemaError>& out) const {
        if (auto it = s.find("maxProperties"); it != s.end() && v.size() > it->get<std::size_t>()) {
            out.push_back({path, "must have at most " + it->dump() + " entries, got " +
                                     std::to_string(v.size())});
            return;
        }
        if (auto it = s.find("required"); it != s.end()) {
            for (const auto& name : *it) {
                if (!v.contains(name.get<std::string>()))
                    out.push_back(
                        {path + "/" + pointer_escape(name.get<std::string>()), "is required"});
            }
        }
        const json* props = nullptr;
        if (auto it = s.find("properties"); it != s.end()) props = &*it;
        const json* additional = nullptr;
        if (auto it = s.find("additionalProperties"); it != s.end()) additional = &*it;
        const json* names = nullptr;
        if (auto it = s.find("propertyNames"); it != s.end()) names = &*it;
        for (auto it = v.begin(); it != v.end(); ++it) {
            const std::string child = path + "/" + pointer_escape(it.key());
            if (names) {
                std::vector<SchemaError> name_errors;
                check(*names, json(it.key()), child, name_errors);
                for (auto& e : name_errors) out.push_back({child, "name " + e.message});
            }
            if (props && props->contains(it.key())) {
                check((*props)[it.key()], it.value(), child, out);
            } else if (additional) {
                if (additional->is_boolean() && !additional->get<bool>())
                    out.push_back({child, "is not a known field" + known_fields(props)});
                else
                    check(*additional, it.value(), child, out);
            }
        }
    }

    static std::string known_fields(const json* props) {
        if (!props || props->empty()) return "";
        std::string s = " (expected one of: ";
        bool first = true;
        for (auto it = props->begin(); it != props->end(); ++it) {
            s += (first ? "" : ", ") + it.key();
            first = false;
        }
        return s + ")";
    }

    // A oneOf branch given as a bare {"$ref": ...}, resolved; null for anything else.
    const json* referenced_or_inline(const json& b) const {
        if (b.is_object() && b.contains("$ref"))
            return b.size() == 1 ? &resolve(b["$ref"].get<std::string>()) : nullptr;
        return b.is_object() ? &b : nullptr;
    }

    // The discriminator of a oneOf: a property that every branch requires and pins with a
    // const of its own, in branches that accept only objects. The instance's value then names
    // the only branch that can match, and just its errors are reported; without one, every
    // branch is tried.
    std::string discriminator(const json& branches) const {
        std::string key;
        std::vector<const json*> pinned;
        for (const auto& b0 : branches) {
            const json* b = referenced_or_inline(b0);
            if (!b || !b->contains("properties") || b->value("type", json()) != "object") return "";
            std::string found;
            for (auto it = (*b)["properties"].begin(); it != (*b)["properties"].end(); ++it) {
                if (it.value().is_object() && it.value().contains("const")) {
                    found = it.key();
                    break;
                }
            }
            if (found.empty() || (!key.empty() && key != found)) return "";
            const json required = b->value("required", json::array());
            if (std::find(required.begin(), required.end(), found) == required.end()) return "";
            const json& value = (*b)["properties"][found]["const"];
            for (const json* p : pinned)
                if (*p == value) return "";
            pinned.push_back(&value);
            key = found;
        }
        return key;
    }

    void check_one_of(const json& branches, const json& v, const std::string& path,
                      std::vector<SchemaError>& out) const {
        const std::string key = discriminator(branches);
        if (!key.empty()) {
            if (!v.is_object()) {
                out.push_back({path, "must be an object, got " + type_name(v)});
                return;
            }
            std::string options;
            for (const auto& b0 : branches) {
                const json& b = *referenced_or_inline(b0);
                const json& pinned = b["properties"][key]["const"];
                options += (options.empty() ? "" : ", ") + pinned.dump();
                if (v.contains(key) && v[key] == pinned) {
                    check(b, v, path, out);
                    return;
                }
            }
            const std::string child = path + "/" + pointer_escape(key);
            if (!v.contains(key))
                out.push_back({child, "is required (one of " + options + ")"});
            else
                out.push_back(
                    {child, "must be one of " + options + ", got " + short_value(v[key])});
            return;
        }
        int matches = 0;
        std::vector<SchemaError> first_errors;
        for (const auto& b : branches) {
            std::vector<SchemaError> errs;
            check(b, v, path, errs);
            if (errs.empty())
                ++matches;
            else if (first_errors.empty())
                first_errors = errs;
        }
        if (matches == 1) return;
        if (matches == 0)
            out.insert(out.end(), first_errors.begin(), first_errors.end());
        else
            out.push_back({path, "matches more than one alternative"});
    }

    const json& root_;
    mutable std::map<std::string, std::wregex> patterns_;
};

void collect_unsupported(const json& schema, const std::string& path,
                         std::vector<std::string>& out) {
    if (!schema.is_object()) return;
    static const std::set<std::string> checked = {"type",
                                                  "const",
                                                  "enum",
                                                  "properties",
                                                  "required",
                                                  "additionalProperties",
                                                  "propertyNames",
                                                  "maxProperties",
                                                  "items",
                                                  "minItems",
                                                  "maxItems",
                                                  "minimum",
                                                  "maximum",
                                                  "exclusiveMinimum",
                                                  "exclusiveMaximum",
                                                  "minLength",
                                                  "maxLength",
                                                  "pattern",
                                                  "oneOf",
                                                  "$ref",
                                                  "$defs"};
    // Identifiers and annotations; "format" asserts nothing under 2020-12's default
    // format-annotation vocabulary (Validation 2020-12, 7.2.1).
    static const std::set<std::string> annotations = {
        "$schema",  "$id",        "$comment", "title",     "description", "default",
        "examples", "deprecated", "readOnly", "writeOnly", "format"};
    for (auto it = schema.begin(); it != schema.end(); ++it) {
        const std::string at = path + "/" + pointer_escape(it.key());
        if (annotations.count(it.key())) continue;
        if (!checked.count(it.key()) || (it.key() == "type" && !it.value().is_string()) ||
            (it.key() == "$ref" && it.value().get<std::string>().rfind("#/", 0) != 0)) {
            out.push_back(at);
            continue;
        }
        if (it.key() == "properties" || it.key() == "$defs") {
            for (auto p = it.value().begin(); p != it.value().end(); ++p)
                collect_unsupported(p.value(), at + "/" + pointer_escape(p.key()), out);
        } else if (it.key() == "oneOf") {
            for (std::size_t i = 0; i < it.value().size(); ++i)
                collect_unsupported(it.value()[i], at + "/" + std::to_string(i), out);
        } else if (it.key() == "items" || it.key() == "additionalProperties" ||
                   it.key() == "propertyNames") {
            collect_unsupported(it.value(), at, out);
        }
    }
}

}  // namespace

std::vector<std::string> unsupported_keywords(const nlohmann::json& schema) {
    std::vector<std::string> out;
    collect_unsupported(schema, "", out);
    return out;
}

std::vector<SchemaError> validate_json(const nlohmann::json& schema,
                                       const nlohmann::json& instance) {
    std::vector<SchemaError> errors;
    Validator(schema).check(schema, instance, "", errors);
    return errors;
}

}  // namespace peridyn
