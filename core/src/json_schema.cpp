#include "peridyn/json_schema.hpp"

#include <cmath>
#include <regex>
#include <sstream>

namespace peridyn {
namespace {

using nlohmann::json;

std::string pointer_escape(const std::string& key) {
    std::string out;
    for (char c : key) {
        if (c == '~') out += "~0";
        else if (c == '/') out += "~1";
        else out += c;
    }
    return out;
}

std::string short_value(const json& v) {
    std::string s = v.dump();
    if (s.size() > 60) s = s.substr(0, 57) + "...";
    return s;
}

std::string number_text(double d) {
    std::ostringstream os;
    os << d;
    return os.str();
}

std::string type_name(const json& v) {
    switch (v.type()) {
        case json::value_t::null: return "null";
        case json::value_t::boolean: return "boolean";
        case json::value_t::number_integer:
        case json::value_t::number_unsigned: return "integer";
        case json::value_t::number_float: return "number";
        case json::value_t::string: return "string";
        case json::value_t::array: return "array";
        case json::value_t::object: return "object";
        default: return "value";
    }
}

bool has_type(const json& v, const std::string& t) {
    if (t == "object") return v.is_object();
    if (t == "array") return v.is_array();
    if (t == "string") return v.is_string();
    if (t == "boolean") return v.is_boolean();
    if (t == "null") return v.is_null();
    if (t == "number") return v.is_number();
    if (t == "integer") {
        if (v.is_number_integer()) return true;
        if (v.is_number_float()) {
            double d = v.get<double>();
            return std::isfinite(d) && std::floor(d) == d && std::fabs(d) < 9e15;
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
            if (v != *it) out.push_back({path, "must be " + it->dump() + ", got " + short_value(v)});
        }
        if (auto it = schema.find("enum"); it != schema.end()) {
            bool found = false;
            std::string options;
            for (const auto& e : *it) {
                if (e == v) found = true;
                options += (options.empty() ? "" : ", ") + e.dump();
            }
            if (!found) out.push_back({path, "must be one of " + options + ", got " + short_value(v)});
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

    const json& resolve(const std::string& ref) const {
        // Only local references ("#/$defs/name") are used by the project's schemas.
        if (ref.rfind("#/", 0) != 0) throw std::runtime_error("unsupported $ref " + ref);
        return root_.at(json::json_pointer(ref.substr(1)));
    }

    void check_number(const json& s, const json& v, const std::string& path,
                      std::vector<SchemaError>& out) const {
        const double d = v.get<double>();
        if (!std::isfinite(d)) {
            out.push_back({path, "must be a finite number"});
            return;
        }
        if (auto it = s.find("exclusiveMinimum"); it != s.end() && !(d > it->get<double>()))
            out.push_back({path, "must be > " + number_text(it->get<double>()) + ", got " + short_value(v)});
        if (auto it = s.find("minimum"); it != s.end() && !(d >= it->get<double>()))
            out.push_back({path, "must be >= " + number_text(it->get<double>()) + ", got " + short_value(v)});
        if (auto it = s.find("exclusiveMaximum"); it != s.end() && !(d < it->get<double>()))
            out.push_back({path, "must be < " + number_text(it->get<double>()) + ", got " + short_value(v)});
        if (auto it = s.find("maximum"); it != s.end() && !(d <= it->get<double>()))
            out.push_back({path, "must be <= " + number_text(it->get<double>()) + ", got " + short_value(v)});
    }

    void check_string(const json& s, const json& v, const std::string& path,
                      std::vector<SchemaError>& out) const {
        const auto& str = v.get_ref<const std::string&>();
        if (auto it = s.find("minLength"); it != s.end() && str.size() < it->get<std::size_t>())
            out.push_back({path, "must have at least " + it->dump() +
                                     (it->get<std::size_t>() == 1 ? " character" : " characters")});
        if (auto it = s.find("maxLength"); it != s.end() && str.size() > it->get<std::size_t>())
            out.push_back({path, "must have at most " + it->dump() + " characters, got " +
                                     std::to_string(str.size())});
        if (auto it = s.find("pattern"); it != s.end() && str.size() <= 4096) {
            if (!std::regex_search(str, std::regex(it->get<std::string>())))
                out.push_back({path, "must match " + it->get<std::string>() + ", got " + short_value(v)});
        }
    }

    void check_array(const json& s, const json& v, const std::string& path,
                     std::vector<SchemaError>& out) const {
        if (auto it = s.find("minItems"); it != s.end() && v.size() < it->get<std::size_t>())
            out.push_back({path, "must have at least " + it->dump() + " items, got " + std::to_string(v.size())});
        if (auto it = s.find("maxItems"); it != s.end() && v.size() > it->get<std::size_t>()) {
            out.push_back({path, "must have at most " + it->dump() + " items, got " + std::to_string(v.size())});
            return;  // don't descend into an oversized array
        }
        if (auto it = s.find("items"); it != s.end()) {
            for (std::size_t i = 0; i < v.size(); ++i) check(*it, v[i], path + "/" + std::to_string(i), out);
        }
    }

    void check_object(const json& s, const json& v, const std::string& path,
                      std::vector<SchemaError>& out) const {
        if (auto it = s.find("maxProperties"); it != s.end() && v.size() > it->get<std::size_t>()) {
            out.push_back({path, "must have at most " + it->dump() + " entries, got " + std::to_string(v.size())});
            return;
        }
        if (auto it = s.find("required"); it != s.end()) {
            for (const auto& name : *it) {
                if (!v.contains(name.get<std::string>()))
                    out.push_back({path + "/" + pointer_escape(name.get<std::string>()), "is required"});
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

    // The discriminator of a oneOf: a property every branch pins with const.
    std::string discriminator(const json& branches) const {
        std::string key;
        for (const auto& b0 : branches) {
            const json& b = b0.contains("$ref") ? resolve(b0["$ref"].get<std::string>()) : b0;
            if (!b.contains("properties")) return "";
            std::string found;
            for (auto it = b["properties"].begin(); it != b["properties"].end(); ++it) {
                if (it.value().is_object() && it.value().contains("const")) {
                    found = it.key();
                    break;
                }
            }
            if (found.empty() || (!key.empty() && key != found)) return "";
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
                const json& b = b0.contains("$ref") ? resolve(b0["$ref"].get<std::string>()) : b0;
                const json& pinned = b["properties"][key]["const"];
                options += (options.empty() ? "" : ", ") + pinned.dump();
                if (v.contains(key) && v[key] == pinned) {
                    check(b, v, path, out);
                    return;
                }
            }
            const std::string child = path + "/" + pointer_escape(key);
            if (!v.contains(key)) out.push_back({child, "is required (one of " + options + ")"});
            else out.push_back({child, "must be one of " + options + ", got " + short_value(v[key])});
            return;
        }
        int matches = 0;
        std::vector<SchemaError> first_errors;
        for (const auto& b : branches) {
            std::vector<SchemaError> errs;
            check(b, v, path, errs);
            if (errs.empty()) ++matches;
            else if (first_errors.empty()) first_errors = errs;
        }
        if (matches == 1) return;
        if (matches == 0) out.insert(out.end(), first_errors.begin(), first_errors.end());
        else out.push_back({path, "matches more than one alternative"});
    }

    const json& root_;
};

}  // namespace

std::vector<SchemaError> validate_json(const nlohmann::json& schema, const nlohmann::json& instance) {
    std::vector<SchemaError> errors;
    Validator(schema).check(schema, instance, "", errors);
    return errors;
}

}  // namespace peridyn
