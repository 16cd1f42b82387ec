// A table as data: each column described once (its name with the unit, how its value
// comes from a row, how the markdown writes it, its key in the validation JSON), and
// which columns the CSV and the markdown show, in their order. The CSV cells, the
// markdown rows and the validation figures are all rendered from the same row values.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

#include "format.hpp"
#include "peridyn/study/study.hpp"

namespace peridyn::study::detail {

// A value before it is written: none (an empty CSV cell, left out of the validation),
// a count, a number, a yes/no (1/0 in the CSV) or a text.
using Value = std::variant<std::monostate, std::int64_t, double, bool, std::string>;

// How the markdown writes a column's value.
struct Format {
    enum class Kind {
        plain,        // as streamed; yes/no for a yes/no
        decimals,     // fixed(v, digits)
        significant,  // num(v, digits)
        percent,      // fixed(100 v, digits) followed by %
    } kind = Kind::plain;
    int digits = 0;
};
inline Format decimals(int d) { return {Format::Kind::decimals, d}; }
inline Format significant(int d) { return {Format::Kind::significant, d}; }
inline Format percent(int d) { return {Format::Kind::percent, d}; }

template <class Row>
struct Column {
    std::string name;  // the CSV header, the unit in it ("max_fx_N")
    std::function<Value(const Row&)> value;
    Format format{};
    // When set, the markdown's own text for the row (a label, "pending", "none by ...").
    std::function<std::string(const Row&)> text{};
    std::string validation{};  // its key in validation<suffix>.json; empty: not there
};

// A markdown column: which column, under which title.
struct Heading {
    std::string column, title;
};

template <class Row>
struct TableSpec {
    std::vector<Column<Row>> columns;
    std::vector<std::string> csv;   // the CSV's columns, by name, in order; empty: no CSV
    std::vector<Heading> markdown;  // the markdown's columns, in order
    // How many leading markdown cells name a row that has not finished; "pending" follows.
    std::size_t key_columns = 1;

    const Column<Row>& column(const std::string& name) const {
        for (const auto& c : columns)
            if (c.name == name) return c;
        throw std::logic_error("table has no column " + name);
    }
};

inline std::string csv_cell(const Value& v) {
    return std::visit(
        [](const auto& x) -> std::string {
            if constexpr (std::is_same_v<std::decay_t<decltype(x)>, std::monostate>)
                return "";
            else
                return cell(x);
        },
        v);
}

// A number that is not finite (F_z never reached Delta_z = 20 mm) is null.
inline nlohmann::json json_value(const Value& v) {
    return std::visit(
        [](const auto& x) -> nlohmann::json {
            using T = std::decay_t<decltype(x)>;
            if constexpr (std::is_same_v<T, std::monostate>)
                return nullptr;
            else if constexpr (std::is_same_v<T, double>)
                return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr);
            else
                return x;
        },
        v);
}

inline std::string markdown_cell(const Value& v, const Format& f) {
    if (std::holds_alternative<std::monostate>(v)) return "";
    if (const auto* s = std::get_if<std::string>(&v)) return *s;
    if (const auto* b = std::get_if<bool>(&v)) return *b ? "yes" : "no";
    const double x =
        std::holds_alternative<double>(v) ? std::get<double>(v) : double(std::get<std::int64_t>(v));
    switch (f.kind) {
        case Format::Kind::decimals:
            return fixed(x, f.digits);
        case Format::Kind::significant:
            return num(x, f.digits);
        case Format::Kind::percent:
            return fixed(100 * x, f.digits) + "%";
        case Format::Kind::plain:
            break;
    }
    std::ostringstream os;
    std::visit(
        [&](const auto& y) {
            if constexpr (std::is_arithmetic_v<std::decay_t<decltype(y)>>) os << y;
        },
        v);
    return os.str();
}

// Builds one table from its rows, in order: the CSV (Table::rows), the markdown.
template <class Row>
class TableWriter {
public:
    TableWriter(const TableSpec<Row>& spec, std::string name) : spec_(spec) {
        table_.name = std::move(name);
        table_.columns = spec.csv;
        markdown_ = "|";
        for (const auto& h : spec.markdown) append_cell(h.title);
        markdown_ += "\n|";
        for (std::size_t k = 0; k < spec.markdown.size(); ++k) markdown_ += "---|";
        markdown_ += "\n";
    }

    // A finished row.
    void add(const Row& row) {
        std::vector<std::string> cells;
        for (const auto& name : spec_.csv) cells.push_back(csv_cell(spec_.column(name).value(row)));
        table_.rows.push_back(std::move(cells));
        markdown_ += "|";
        for (const auto& h : spec_.markdown) append_cell(text(spec_.column(h.column), row));
        markdown_ += "\n";
        ++rows_;
    }
    // A row whose member has not finished: only its key cells are known.
    void pending(const Row& row, const std::string& member_key) {
        table_.pending.push_back(member_key);
        markdown_ += "|";
        for (std::size_t k = 0; k < spec_.key_columns; ++k)
            append_cell(text(spec_.column(spec_.markdown[k].column), row));
        markdown_ += " pending |";
        for (std::size_t k = spec_.key_columns + 1; k < spec_.markdown.size(); ++k)
            markdown_ += "  |";
        markdown_ += "\n";
        ++rows_;
    }
    // The row's figures that the validation JSON keeps, into `into`.
    void validate(const Row& row, nlohmann::json& into) const {
        for (const auto& c : spec_.columns) {
            if (c.validation.empty()) continue;
            const Value v = c.value(row);
            if (!std::holds_alternative<std::monostate>(v)) into[c.validation] = json_value(v);
        }
    }

    std::size_t rows() const { return rows_; }
    // The header and the rows so far.
    const std::string& markdown() const { return markdown_; }
    // The table, with `markdown` (the rows and any notes under them) as its markdown.
    Table table(std::string markdown) const {
        Table t = table_;
        t.markdown = std::move(markdown);
        return t;
    }

private:
    void append_cell(const std::string& text) {
        markdown_ += ' ';
        markdown_ += text;
        markdown_ += " |";
    }
    static std::string text(const Column<Row>& c, const Row& row) {
        return c.text ? c.text(row) : markdown_cell(c.value(row), c.format);
    }

    const TableSpec<Row>& spec_;
    Table table_;
    std::string markdown_;
    std::size_t rows_ = 0;
};

}  // namespace peridyn::study::detail
