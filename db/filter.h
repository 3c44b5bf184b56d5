#pragma once
/// \file Which bodies a query looks at: sex, an age range and a `--where` expression
/// over catalogue measurements, parsed by a small safe parser and compiled to SQL
/// with bound parameters (the user's text never reaches SQL).
///
///     WhereClause w = parse_where("waist_girth > 800 and stature < 1700");
///     // w.names() == {"waist_girth", "stature"}
///     // w.to_sql(column) == "(v0 > ? AND v1 < ?)" with params {800, 1700}
///
/// Grammar (keywords in any case):
///
///     expr       := and_expr ("or" and_expr)*
///     and_expr   := not_expr ("and" not_expr)*
///     not_expr   := "not" not_expr | "(" expr ")" | comparison
///     comparison := operand ("<" | "<=" | ">" | ">=" | "=" | "==" | "!=" | "<>") operand
///     operand    := catalogue name | "age" | number (optionally signed)

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace sartor::db {

/// A parsed `--where` expression.
class WhereClause {
 public:
  struct Node;
  /// The catalogue names it uses, in order of first use ("age" is not one).
  const std::vector<std::string>& names() const { return names_; }
  /// True for an empty expression (matches every body).
  bool empty() const { return root_ == nullptr; }
  /// \brief SQL text with `?` placeholders; `column(name)` gives the SQL column
  /// expression of a catalogue name or "age". Numbers are appended to `params` in
  /// placeholder order.
  std::string to_sql(const std::function<std::string(const std::string&)>& column,
                     std::vector<double>& params) const;

 private:
  friend WhereClause parse_where(const std::string& text);
  std::shared_ptr<const Node> root_{};
  std::vector<std::string> names_{};
};

/// \brief Parse an expression (see the grammar above); "" parses to an empty clause.
/// \throw InvalidInputError naming the offending token and its column: an unknown
/// character or word (not a catalogue name, "age", a number or keyword), a missing
/// operand or parenthesis, or trailing text.
WhereClause parse_where(const std::string& text);

/// The bodies a query covers.
struct BodyFilter {
  std::optional<std::string> sex{};  ///< "female", "male" or "unknown"; none: all
  std::optional<double> age_min{};   ///< years, inclusive
  std::optional<double> age_max{};   ///< years, inclusive
  std::string where{};               ///< a parse_where expression ("" for none)
};

/// \brief Parse "MIN:MAX" (either side may be empty) into an age range.
/// \throw InvalidInputError naming the text.
void parse_age_range(const std::string& text, BodyFilter& filter);

}  // namespace sartor::db
