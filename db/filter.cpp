#include "db/filter.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>

#include "modeling/core/catalogue.h"
#include "modeling/core/errors.h"

namespace sartor::db {

struct WhereClause::Node {
  enum Kind { kOr, kAnd, kNot, kCompare } kind = kCompare;
  std::shared_ptr<const Node> a, b;  // children (kNot: a only)
  // kCompare: each side is a name or a number
  std::string lhs_name, rhs_name;
  double lhs_value = 0, rhs_value = 0;
  std::string op;  // SQL operator: < <= > >= = <>
};

namespace {

using Node = WhereClause::Node;

struct Token {
  enum Kind { kName, kNumber, kOp, kOpen, kClose, kAnd, kOr, kNot, kEnd } kind = kEnd;
  std::string text;
  double number = 0;
  std::size_t column = 0;  // 1-based
};

[[noreturn]] void refuse(const std::string& what, std::size_t column) {
  throw InvalidInputError(fmt::format("--where: {} at column {}", what, column));
}

std::vector<Token> tokenize(const std::string& s) {
  std::vector<Token> out;
  std::size_t i = 0;
  while (i < s.size()) {
    const char c = s[i];
    if (std::isspace(static_cast<unsigned char>(c))) {
      ++i;
      continue;
    }
    Token t;
    t.column = i + 1;
    if (std::isalpha(static_cast<unsigned char>(c)) || c == '_') {
      std::size_t j = i;
      while (j < s.size() && (std::isalnum(static_cast<unsigned char>(s[j])) || s[j] == '_')) ++j;
      t.text = s.substr(i, j - i);
      std::string lower = t.text;
      for (char& ch : lower) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
      if (lower == "and") t.kind = Token::kAnd;
      else if (lower == "or") t.kind = Token::kOr;
      else if (lower == "not") t.kind = Token::kNot;
      else if (lower == "age") { t.kind = Token::kName; t.text = "age"; }
      else {
        if (modeling::builtin_catalogue().find(t.text) < 0)
          refuse(fmt::format("unknown name '{}' (not a catalogue measurement or 'age'; see "
                             "sartor catalogue)", t.text), t.column);
        t.kind = Token::kName;
      }
      i = j;
    } else if (std::isdigit(static_cast<unsigned char>(c)) || c == '.') {
      std::size_t j = i;
      while (j < s.size() && (std::isdigit(static_cast<unsigned char>(s[j])) || s[j] == '.')) ++j;
      if (j < s.size() && (s[j] == 'e' || s[j] == 'E')) {
        std::size_t k = j + 1;
        if (k < s.size() && (s[k] == '+' || s[k] == '-')) ++k;
        if (k < s.size() && std::isdigit(static_cast<unsigned char>(s[k]))) {
          j = k;
          while (j < s.size() && std::isdigit(static_cast<unsigned char>(s[j]))) ++j;
        }
      }
      t.text = s.substr(i, j - i);
      const auto res = std::from_chars(t.text.data(), t.text.data() + t.text.size(), t.number);
      if (res.ec != std::errc() || res.ptr != t.text.data() + t.text.size() || !std::isfinite(t.number))
        refuse(fmt::format("malformed number '{}'", t.text), t.column);
      if (j < s.size() && (std::isalpha(static_cast<unsigned char>(s[j])) || s[j] == '_'))
        refuse(fmt::format("unknown token '{}'", s.substr(i, j + 1 - i)), t.column);
      t.kind = Token::kNumber;
      i = j;
    } else if (c == '(' || c == ')') {
      t.kind = c == '(' ? Token::kOpen : Token::kClose;
      t.text = std::string(1, c);
      ++i;
    } else if (c == '<' || c == '>' || c == '=' || c == '!') {
      std::string op(1, c);
      if (i + 1 < s.size() && (s[i + 1] == '=' || (c == '<' && s[i + 1] == '>'))) op += s[i + 1];
      if (op == "!") refuse("unknown token '!'", t.column);
      t.kind = Token::kOp;
      t.text = op == "==" ? "=" : op == "!=" ? "<>" : op;
      i += op.size();
    } else if (c == '-' || c == '+') {
      // A sign belongs to the number after it, and only where an operand may start.
      const bool operand_may_start =
          out.empty() || out.back().kind == Token::kOp || out.back().kind == Token::kOpen ||
          out.back().kind == Token::kAnd || out.back().kind == Token::kOr || out.back().kind == Token::kNot;
      if (!operand_may_start)
        refuse(fmt::format("unknown token '{}' (arithmetic is not supported)", c), t.column);
      std::size_t j = i + 1;
      while (j < s.size() && std::isspace(static_cast<unsigned char>(s[j]))) ++j;
      if (j >= s.size() || !(std::isdigit(static_cast<unsigned char>(s[j])) || s[j] == '.'))
        refuse(fmt::format("unknown token '{}' (arithmetic is not supported)", c), t.column);
      auto rest = tokenize(s.substr(j, std::string::npos));
      // Re-tokenising the tail is simplest; shift its columns back into place.
      for (auto& r : rest) r.column += j;
      if (rest.empty() || rest.front().kind != Token::kNumber)
        refuse(fmt::format("unknown token '{}'", c), t.column);
      rest.front().number = c == '-' ? -rest.front().number : rest.front().number;
      rest.front().column = t.column;
      rest.pop_back();  // its kEnd
      out.insert(out.end(), rest.begin(), rest.end());
      i = s.size();
      continue;
    } else {
      refuse(fmt::format("unknown token '{}'", c), t.column);
    }
    out.push_back(std::move(t));
  }
  Token end;
  end.column = s.size() + 1;
  out.push_back(end);
  return out;
}

class Parser {
 public:
  Parser(std::vector<Token> tokens, std::vector<std::string>& names)
      : t_(std::move(tokens)), names_(names) {}

  std::shared_ptr<const Node> parse() {
    auto n = expr();
    if (peek().kind != Token::kEnd) refuse(fmt::format("unexpected '{}'", peek().text), peek().column);
    return n;
  }

 private:
  const Token& peek() const { return t_[pos_]; }
  const Token& next() { return t_[pos_++]; }

  std::shared_ptr<const Node> expr() {
    auto left = and_expr();
    while (peek().kind == Token::kOr) {
      next();
      auto n = std::make_shared<Node>();
      n->kind = Node::kOr;
      n->a = left;
      n->b = and_expr();
      left = n;
    }
    return left;
  }
  std::shared_ptr<const Node> and_expr() {
    auto left = not_expr();
    while (peek().kind == Token::kAnd) {
      next();
      auto n = std::make_shared<Node>();
      n->kind = Node::kAnd;
      n->a = left;
      n->b = not_expr();
      left = n;
    }
    return left;
  }
  std::shared_ptr<const Node> not_expr() {
    if (peek().kind == Token::kNot) {
      next();
      auto n = std::make_shared<Node>();
      n->kind = Node::kNot;
      n->a = not_expr();
      return n;
    }
    if (peek().kind == Token::kOpen) {
      const std::size_t col = next().column;
      auto n = expr();
      if (peek().kind != Token::kClose) refuse(fmt::format("missing ')' for the '(' at column {}", col), peek().column);
      next();
      return n;
    }
    return comparison();
  }
  void operand(std::string& name, double& value) {
    const Token& t = next();
    if (t.kind == Token::kName) {
      name = t.text;
      if (name != "age" && std::find(names_.begin(), names_.end(), name) == names_.end())
        names_.push_back(name);
    } else if (t.kind == Token::kNumber) {
      value = t.number;
    } else {
      refuse(t.kind == Token::kEnd ? std::string("missing operand at the end")
                                   : fmt::format("expected a measurement or a number, not '{}'", t.text),
             t.column);
    }
  }
  std::shared_ptr<const Node> comparison() {
    auto n = std::make_shared<Node>();
    operand(n->lhs_name, n->lhs_value);
    const Token& op = next();
    if (op.kind != Token::kOp)
      refuse(op.kind == Token::kEnd ? std::string("missing comparison at the end")
                                    : fmt::format("expected a comparison (<, <=, >, >=, =, !=), not '{}'", op.text),
             op.column);
    n->op = op.text;
    operand(n->rhs_name, n->rhs_value);
    return n;
  }

  std::vector<Token> t_;
  std::size_t pos_ = 0;
  std::vector<std::string>& names_;
};

std::string node_sql(const Node& n, const std::function<std::string(const std::string&)>& column,
                     std::vector<double>& params) {
  switch (n.kind) {
    case Node::kOr:
    case Node::kAnd: {
      // Left before right: the parameters must follow the placeholders' order.
      const std::string l = node_sql(*n.a, column, params);
      const std::string r = node_sql(*n.b, column, params);
      return "(" + l + (n.kind == Node::kOr ? " OR " : " AND ") + r + ")";
    }
    case Node::kNot:
      return "(NOT " + node_sql(*n.a, column, params) + ")";
    case Node::kCompare: break;
  }
  auto side = [&](const std::string& name, double value) {
    if (!name.empty()) return column(name);
    params.push_back(value);
    return std::string("?");
  };
  const std::string l = side(n.lhs_name, n.lhs_value);
  const std::string r = side(n.rhs_name, n.rhs_value);
  return "(" + l + " " + n.op + " " + r + ")";
}

}  // namespace

WhereClause parse_where(const std::string& text) {
  WhereClause w;
  auto tokens = tokenize(text);
  if (tokens.size() == 1) return w;
  Parser p(std::move(tokens), w.names_);
  w.root_ = p.parse();
  return w;
}

std::string WhereClause::to_sql(const std::function<std::string(const std::string&)>& column,
                                std::vector<double>& params) const {
  if (!root_) return "1";
  return node_sql(*root_, column, params);
}

void parse_age_range(const std::string& text, BodyFilter& filter) {
  const auto colon = text.find(':');
  if (colon == std::string::npos)
    throw InvalidInputError(fmt::format("--age '{}': expected MIN:MAX (years; either may be empty)", text));
  auto number = [&](const std::string& part) -> std::optional<double> {
    if (part.empty()) return std::nullopt;
    double v = 0;
    const auto res = std::from_chars(part.data(), part.data() + part.size(), v);
    if (res.ec != std::errc() || res.ptr != part.data() + part.size() || !std::isfinite(v) || v < 0)
      throw InvalidInputError(fmt::format("--age '{}': '{}' is not an age in years", text, part));
    return v;
  };
  filter.age_min = number(text.substr(0, colon));
  filter.age_max = number(text.substr(colon + 1));
  if (filter.age_min && filter.age_max && *filter.age_min > *filter.age_max)
    throw InvalidInputError(fmt::format("--age '{}': MIN is above MAX", text));
}

}  // namespace sartor::db
