#include "drivers/emulators/urscript_interpreter.h"

#include <cctype>
#include <cmath>
#include <cstring>
#include <map>
#include <sstream>

namespace pb::urscript {

// ---- values ---------------------------------------------------------------------------------
std::string Value::KindName(Kind k) {
  switch (k) {
    case Kind::kNone: return "none";
    case Kind::kBool: return "bool";
    case Kind::kInt: return "int";
    case Kind::kFloat: return "float";
    case Kind::kString: return "string";
    case Kind::kList: return "list";
  }
  return "?";
}

double Value::AsNumber(int line, const char* what) const {
  if (kind == Kind::kInt) return static_cast<double>(i);
  if (kind == Kind::kFloat) return f;
  throw ScriptError(line, std::string(what) + ": expected a number, got " + KindName(kind));
}

std::string Value::ToText() const {
  switch (kind) {
    case Kind::kNone: return "None";
    case Kind::kBool: return b ? "True" : "False";
    case Kind::kInt: return std::to_string(i);
    case Kind::kFloat: {
      std::ostringstream os;
      os << f;
      return os.str();
    }
    case Kind::kString: return s;
    case Kind::kList: {
      std::string out = "[";
      for (std::size_t k = 0; k < list.size(); ++k) out += (k ? ", " : "") + list[k].ToText();
      return out + "]";
    }
  }
  return "?";
}

// ---- syntax tree ----------------------------------------------------------------------------
struct Program::Node {
  enum class Kind { kLiteral, kVar, kList, kCall, kUnary, kBinary, kIndex };
  Kind kind = Kind::kLiteral;
  int line = 0;
  Value literal;
  std::string name;  // variable, function or operator
  std::vector<std::unique_ptr<Node>> children;
  std::vector<std::string> keywords;  // for calls: names of the last keywords.size() children
};

struct Program::Stmt {
  enum class Kind { kExpr, kAssign, kIndexAssign, kIf, kWhile, kBreak, kContinue, kHalt, kReturn, kPass };
  Kind kind = Kind::kExpr;
  int line = 0;
  std::string name;
  std::unique_ptr<Node> expr, index;
  std::vector<std::unique_ptr<Node>> conds;
  std::vector<std::vector<std::unique_ptr<Stmt>>> bodies;  // if: one per cond (+ else)
};

namespace {

using Node = Program::Node;
using Stmt = Program::Stmt;
using Block = std::vector<std::unique_ptr<Stmt>>;

// ---- lexer ----------------------------------------------------------------------------------
struct Token {
  enum class Kind { kName, kInt, kFloat, kString, kOp, kEnd };
  Kind kind = Kind::kEnd;
  std::string text;
  long long i = 0;
  double f = 0.0;
};

std::vector<Token> Lex(const std::string& s, int line) {
  std::vector<Token> out;
  std::size_t p = 0;
  while (p < s.size()) {
    const char c = s[p];
    if (c == ' ' || c == '\t' || c == '\r') {
      ++p;
    } else if (std::isalpha(static_cast<unsigned char>(c)) || c == '_') {
      std::size_t q = p;
      while (q < s.size() && (std::isalnum(static_cast<unsigned char>(s[q])) || s[q] == '_')) ++q;
      out.push_back({Token::Kind::kName, s.substr(p, q - p)});
      p = q;
    } else if (std::isdigit(static_cast<unsigned char>(c)) ||
               (c == '.' && p + 1 < s.size() && std::isdigit(static_cast<unsigned char>(s[p + 1])))) {
      std::size_t q = p;
      bool is_float = false;
      while (q < s.size() && std::isdigit(static_cast<unsigned char>(s[q]))) ++q;
      if (q < s.size() && s[q] == '.') {
        is_float = true;
        ++q;
        while (q < s.size() && std::isdigit(static_cast<unsigned char>(s[q]))) ++q;
      }
      if (q < s.size() && (s[q] == 'e' || s[q] == 'E')) {
        std::size_t r = q + 1;
        if (r < s.size() && (s[r] == '+' || s[r] == '-')) ++r;
        if (r < s.size() && std::isdigit(static_cast<unsigned char>(s[r]))) {
          is_float = true;
          q = r;
          while (q < s.size() && std::isdigit(static_cast<unsigned char>(s[q]))) ++q;
        }
      }
      const std::string text = s.substr(p, q - p);
      Token t;
      t.text = text;
      try {
        if (is_float) {
          t.kind = Token::Kind::kFloat;
          t.f = std::stod(text);
        } else {
          t.kind = Token::Kind::kInt;
          t.i = std::stoll(text);
        }
      } catch (const std::exception&) {
        throw ScriptError(line, "number '" + text.substr(0, 30) + "' out of range");
      }
      out.push_back(t);
      p = q;
    } else if (c == '"' || c == '\'') {
      const std::size_t q = s.find(c, p + 1);
      if (q == std::string::npos) throw ScriptError(line, "unterminated string");
      Token t;
      t.kind = Token::Kind::kString;
      t.text = s.substr(p + 1, q - p - 1);
      out.push_back(t);
      p = q + 1;
    } else {
      static const char* kTwo[] = {"==", "!=", "<=", ">="};
      bool two = false;
      for (const char* op : kTwo) {
        if (s.compare(p, 2, op) == 0) {
          out.push_back({Token::Kind::kOp, op});
          p += 2;
          two = true;
          break;
        }
      }
      if (two) continue;
      if (std::string("()[],:=+-*/%<>").find(c) == std::string::npos) {
        const auto u = static_cast<unsigned char>(c);
        throw ScriptError(line, "unexpected character " +
                                    (u >= 0x20 && u < 0x7f ? std::string("'") + c + "'"
                                                           : "code " + std::to_string(u)));
      }
      out.push_back({Token::Kind::kOp, std::string(1, c)});
      ++p;
    }
  }
  out.push_back({Token::Kind::kEnd, ""});
  return out;
}

// ---- expression parser ----------------------------------------------------------------------
class ExprParser {
 public:
  ExprParser(const std::vector<Token>& t, std::size_t begin, std::size_t end, int line)
      : t_(t), p_(begin), end_(end), line_(line) {}

  std::unique_ptr<Node> ParseAll() {
    auto e = Or();
    if (p_ != end_) throw ScriptError(line_, "unexpected '" + t_[p_].text + "' in expression");
    return e;
  }

 private:
  const Token& Peek() const {
    static const Token kEnd;
    return p_ < end_ ? t_[p_] : kEnd;
  }
  bool IsOp(const char* op) const {
    return Peek().kind == Token::Kind::kOp && Peek().text == op;
  }
  bool IsName(const char* n) const {
    return Peek().kind == Token::Kind::kName && Peek().text == n;
  }
  void Expect(const char* op) {
    if (!IsOp(op)) {
      throw ScriptError(line_, std::string("expected '") + op + "', got '" +
                                   (p_ < end_ ? t_[p_].text : std::string("end of line")) + "'");
    }
    ++p_;
  }
  std::unique_ptr<Node> Make(Node::Kind k, std::string name = {}) {
    auto n = std::make_unique<Node>();
    n->kind = k;
    n->line = line_;
    n->name = std::move(name);
    return n;
  }
  std::unique_ptr<Node> Binary(std::string op, std::unique_ptr<Node> l, std::unique_ptr<Node> r) {
    auto n = Make(Node::Kind::kBinary, std::move(op));
    n->children.push_back(std::move(l));
    n->children.push_back(std::move(r));
    return n;
  }

  std::unique_ptr<Node> Or() {
    auto l = And();
    while (IsName("or")) {
      ++p_;
      l = Binary("or", std::move(l), And());
    }
    return l;
  }
  std::unique_ptr<Node> And() {
    auto l = Not();
    while (IsName("and")) {
      ++p_;
      l = Binary("and", std::move(l), Not());
    }
    return l;
  }
  std::unique_ptr<Node> Not() {
    if (IsName("not")) {
      ++p_;
      auto n = Make(Node::Kind::kUnary, "not");
      n->children.push_back(Not());
      return n;
    }
    return Compare();
  }
  std::unique_ptr<Node> Compare() {
    auto l = Sum();
    for (const char* op : {"==", "!=", "<=", ">=", "<", ">"}) {
      if (IsOp(op)) {
        ++p_;
        return Binary(op, std::move(l), Sum());
      }
    }
    return l;
  }
  std::unique_ptr<Node> Sum() {
    auto l = Product();
    while (IsOp("+") || IsOp("-")) {
      const std::string op = t_[p_++].text;
      l = Binary(op, std::move(l), Product());
    }
    return l;
  }
  std::unique_ptr<Node> Product() {
    auto l = Unary();
    while (IsOp("*") || IsOp("/") || IsOp("%")) {
      const std::string op = t_[p_++].text;
      l = Binary(op, std::move(l), Unary());
    }
    return l;
  }
  std::unique_ptr<Node> Unary() {
    if (IsOp("-") || IsOp("+")) {
      const std::string op = t_[p_++].text;
      auto n = Make(Node::Kind::kUnary, op);
      n->children.push_back(Unary());
      return n;
    }
    return Postfix();
  }
  std::unique_ptr<Node> Postfix() {
    auto e = Atom();
    while (IsOp("[")) {
      ++p_;
      auto n = Make(Node::Kind::kIndex);
      n->children.push_back(std::move(e));
      n->children.push_back(Or());
      Expect("]");
      e = std::move(n);
    }
    return e;
  }
  std::unique_ptr<Node> Atom() {
    if (++depth_ > 64) throw ScriptError(line_, "expression nested too deeply");
    struct Depth {
      int& d;
      ~Depth() { --d; }
    } guard{depth_};
    const Token& t = Peek();
    switch (t.kind) {
      case Token::Kind::kInt: {
        ++p_;
        auto n = Make(Node::Kind::kLiteral);
        n->literal = Value::Int(t.i);
        return n;
      }
      case Token::Kind::kFloat: {
        ++p_;
        auto n = Make(Node::Kind::kLiteral);
        n->literal = Value::Float(t.f);
        return n;
      }
      case Token::Kind::kString: {
        ++p_;
        auto n = Make(Node::Kind::kLiteral);
        n->literal = Value::String(t.text);
        return n;
      }
      case Token::Kind::kName: {
        ++p_;
        if (t.text == "True" || t.text == "False") {
          auto n = Make(Node::Kind::kLiteral);
          n->literal = Value::Bool(t.text == "True");
          return n;
        }
        if (t.text == "p" && IsOp("[")) {
          throw ScriptError(line_, "pose literals p[...] are not supported by the emulator");
        }
        if (IsOp("(")) {
          ++p_;
          auto n = Make(Node::Kind::kCall, t.text);
          if (!IsOp(")")) {
            for (;;) {
              // keyword argument: name '=' expr (but not '==')
              if (Peek().kind == Token::Kind::kName && p_ + 1 < end_ &&
                  t_[p_ + 1].kind == Token::Kind::kOp && t_[p_ + 1].text == "=") {
                n->keywords.push_back(t_[p_].text);
                p_ += 2;
                n->children.push_back(Or());
              } else {
                if (!n->keywords.empty()) {
                  throw ScriptError(line_, "positional argument after a keyword argument");
                }
                n->children.push_back(Or());
              }
              if (IsOp(",")) {
                ++p_;
                continue;
              }
              break;
            }
          }
          Expect(")");
          return n;
        }
        return Make(Node::Kind::kVar, t.text);
      }
      case Token::Kind::kOp:
        if (t.text == "(") {
          ++p_;
          auto e = Or();
          Expect(")");
          return e;
        }
        if (t.text == "[") {
          ++p_;
          auto n = Make(Node::Kind::kList);
          if (!IsOp("]")) {
            for (;;) {
              n->children.push_back(Or());
              if (IsOp(",")) {
                ++p_;
                continue;
              }
              break;
            }
          }
          Expect("]");
          return n;
        }
        throw ScriptError(line_, "unexpected '" + t.text + "'");
      case Token::Kind::kEnd:
        break;
    }
    throw ScriptError(line_, "expression expected");
  }

  const std::vector<Token>& t_;
  std::size_t p_, end_;
  int line_;
  int depth_ = 0;
};

std::unique_ptr<Node> ParseExpr(const std::vector<Token>& t, std::size_t b, std::size_t e, int line) {
  if (b >= e) throw ScriptError(line, "expression expected");
  return ExprParser(t, b, e, line).ParseAll();
}

// ---- statement parser -----------------------------------------------------------------------
struct Line {
  int no = 0;
  std::string text;  // comment stripped, trimmed
};

std::string StripComment(const std::string& s) {
  char quote = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (quote) {
      if (c == quote) quote = 0;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '#') {
      return s.substr(0, i);
    }
  }
  return s;
}

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

bool StartsWithWord(const std::string& s, const char* w) {
  const std::size_t n = std::strlen(w);
  return s.compare(0, n, w) == 0 &&
         (s.size() == n || !(std::isalnum(static_cast<unsigned char>(s[n])) || s[n] == '_'));
}

class StmtParser {
 public:
  explicit StmtParser(std::vector<Line> lines) : lines_(std::move(lines)) {}

  // Parses statements until a line starting with one of `stops` (returned in *stop, with its
  // index), or the end (stop = "").
  Block ParseBlock(const std::vector<const char*>& stops, std::string* stop, int depth) {
    if (depth > 32) throw ScriptError(Current().no, "blocks nested too deeply");
    Block out;
    while (pos_ < lines_.size()) {
      const Line& l = lines_[pos_];
      for (const char* s : stops) {
        if (StartsWithWord(l.text, s)) {
          *stop = s;
          return out;
        }
      }
      out.push_back(ParseStatement(depth));
    }
    *stop = "";
    return out;
  }

  const Line& Current() const {
    static const Line kNone{0, ""};
    return pos_ < lines_.size() ? lines_[pos_] : (lines_.empty() ? kNone : lines_.back());
  }
  std::size_t pos() const { return pos_; }
  void Advance() { ++pos_; }
  bool AtEnd() const { return pos_ >= lines_.size(); }

 private:
  // "KEYWORD expr:" -> expr tokens range
  std::unique_ptr<Node> HeaderCondition(const Line& l, const char* keyword) {
    const auto toks = Lex(l.text, l.no);
    if (toks.size() < 3 || !(toks[toks.size() - 2].kind == Token::Kind::kOp &&
                             toks[toks.size() - 2].text == ":")) {
      throw ScriptError(l.no, std::string("'") + keyword + "' line must end with ':'");
    }
    return ParseExpr(toks, 1, toks.size() - 2, l.no);
  }

  std::unique_ptr<Stmt> ParseStatement(int depth) {
    const Line l = lines_[pos_++];
    auto st = std::make_unique<Stmt>();
    st->line = l.no;
    if (StartsWithWord(l.text, "while")) {
      st->kind = Stmt::Kind::kWhile;
      st->conds.push_back(HeaderCondition(l, "while"));
      std::string stop;
      st->bodies.push_back(ParseBlock({"end", "elif", "else"}, &stop, depth + 1));
      if (stop != "end") throw ScriptError(l.no, "'while' without a matching 'end'");
      ExpectBare("end");
      return st;
    }
    if (StartsWithWord(l.text, "if")) {
      st->kind = Stmt::Kind::kIf;
      st->conds.push_back(HeaderCondition(l, "if"));
      for (;;) {
        std::string stop;
        st->bodies.push_back(ParseBlock({"end", "elif", "else"}, &stop, depth + 1));
        if (stop.empty()) throw ScriptError(l.no, "'if' without a matching 'end'");
        const Line& s = lines_[pos_];
        if (stop == "end") {
          ExpectBare("end");
          return st;
        }
        if (stop == "elif") {
          st->conds.push_back(HeaderCondition(s, "elif"));
          ++pos_;
          continue;
        }
        // else
        if (Trim(s.text) != "else:") throw ScriptError(s.no, "'else' must be 'else:' on its own");
        ++pos_;
        st->bodies.push_back(ParseBlock({"end", "elif", "else"}, &stop, depth + 1));
        if (stop != "end") throw ScriptError(s.no, "'else' block must be closed by 'end'");
        ExpectBare("end");
        return st;
      }
    }
    for (const char* kw : {"def", "sec", "thread", "for", "run", "kill", "join"}) {
      if (StartsWithWord(l.text, kw)) {
        throw ScriptError(l.no, std::string("'") + kw + "' inside a program is not supported by the emulator");
      }
    }
    if (l.text == "break") { st->kind = Stmt::Kind::kBreak; return st; }
    if (l.text == "continue") { st->kind = Stmt::Kind::kContinue; return st; }
    if (l.text == "halt") { st->kind = Stmt::Kind::kHalt; return st; }
    if (l.text == "pass") { st->kind = Stmt::Kind::kPass; return st; }
    auto toks = Lex(l.text, l.no);
    std::size_t b = 0;
    if (StartsWithWord(l.text, "return")) {
      st->kind = Stmt::Kind::kReturn;
      if (toks.size() > 2) st->expr = ParseExpr(toks, 1, toks.size() - 1, l.no);
      return st;
    }
    if (toks[0].kind == Token::Kind::kName && (toks[0].text == "global" || toks[0].text == "local")) {
      b = 1;
    }
    // Assignment: NAME = expr or NAME[expr] = expr (top-level '=').
    std::size_t eq = 0;
    int nest = 0;
    for (std::size_t k = b; k + 1 < toks.size(); ++k) {
      const auto& t = toks[k];
      if (t.kind != Token::Kind::kOp) continue;
      if (t.text == "(" || t.text == "[") ++nest;
      if (t.text == ")" || t.text == "]") --nest;
      if (t.text == "=" && nest == 0) {
        eq = k;
        break;
      }
    }
    if (eq > 0) {
      if (toks[b].kind != Token::Kind::kName) throw ScriptError(l.no, "assignment needs a variable name");
      st->name = toks[b].text;
      if (eq == b + 1) {
        st->kind = Stmt::Kind::kAssign;
      } else if (toks[b + 1].kind == Token::Kind::kOp && toks[b + 1].text == "[" &&
                 toks[eq - 1].kind == Token::Kind::kOp && toks[eq - 1].text == "]") {
        st->kind = Stmt::Kind::kIndexAssign;
        st->index = ParseExpr(toks, b + 2, eq - 1, l.no);
      } else {
        throw ScriptError(l.no, "cannot assign to this expression");
      }
      st->expr = ParseExpr(toks, eq + 1, toks.size() - 1, l.no);
      return st;
    }
    if (b != 0) throw ScriptError(l.no, "'" + toks[0].text + "' must be followed by an assignment");
    st->kind = Stmt::Kind::kExpr;
    st->expr = ParseExpr(toks, 0, toks.size() - 1, l.no);
    if (st->expr->kind != Node::Kind::kCall) {
      throw ScriptError(l.no, "a statement must be a call or an assignment");
    }
    return st;
  }

  void ExpectBare(const char* kw) {
    const Line& l = lines_[pos_];
    if (Trim(l.text) != kw) throw ScriptError(l.no, std::string("'") + kw + "' must stand alone");
    ++pos_;
  }

  std::vector<Line> lines_;
  std::size_t pos_ = 0;
};

// ---- interpreter ----------------------------------------------------------------------------
enum class Flow { kNormal, kBreak, kContinue, kHalt };

class Interpreter {
 public:
  explicit Interpreter(ScriptHost& host) : host_(host) {}

  Flow Exec(const Block& block) {
    for (const auto& st : block) {
      const Flow f = Exec(*st);
      if (f != Flow::kNormal) return f;
    }
    return Flow::kNormal;
  }

 private:
  Flow Exec(const Stmt& st) {
    host_.BeforeStatement(st.line);
    switch (st.kind) {
      case Stmt::Kind::kExpr:
        Eval(*st.expr);
        return Flow::kNormal;
      case Stmt::Kind::kAssign:
        vars_[st.name] = Eval(*st.expr);
        return Flow::kNormal;
      case Stmt::Kind::kIndexAssign: {
        auto it = vars_.find(st.name);
        if (it == vars_.end()) throw ScriptError(st.line, "variable '" + st.name + "' is not defined");
        if (it->second.kind != Value::Kind::kList) {
          throw ScriptError(st.line, "'" + st.name + "' is not a list");
        }
        const std::size_t k = Index(Eval(*st.index), it->second.list.size(), st.line);
        it->second.list[k] = Eval(*st.expr);
        return Flow::kNormal;
      }
      case Stmt::Kind::kIf:
        for (std::size_t k = 0; k < st.conds.size(); ++k) {
          if (Truth(Eval(*st.conds[k]), st.line)) return Exec(st.bodies[k]);
        }
        if (st.bodies.size() > st.conds.size()) return Exec(st.bodies.back());
        return Flow::kNormal;
      case Stmt::Kind::kWhile:
        for (;;) {
          host_.BeforeStatement(st.line);
          if (!Truth(Eval(*st.conds[0]), st.line)) return Flow::kNormal;
          const Flow f = Exec(st.bodies[0]);
          if (f == Flow::kBreak) return Flow::kNormal;
          if (f == Flow::kHalt) return f;
        }
      case Stmt::Kind::kBreak: return Flow::kBreak;
      case Stmt::Kind::kContinue: return Flow::kContinue;
      case Stmt::Kind::kHalt:
      case Stmt::Kind::kReturn: return Flow::kHalt;
      case Stmt::Kind::kPass: return Flow::kNormal;
    }
    return Flow::kNormal;
  }

  static bool Truth(const Value& v, int line) {
    if (v.kind != Value::Kind::kBool) {
      throw ScriptError(line, "condition must be a bool, got " + Value::KindName(v.kind));
    }
    return v.b;
  }

  static std::size_t Index(const Value& v, std::size_t size, int line) {
    if (v.kind != Value::Kind::kInt) throw ScriptError(line, "list index must be an int");
    if (v.i < 0 || static_cast<std::size_t>(v.i) >= size) {
      throw ScriptError(line, "list index " + std::to_string(v.i) + " out of range (size " +
                                  std::to_string(size) + ")");
    }
    return static_cast<std::size_t>(v.i);
  }

  static bool Equal(const Value& a, const Value& b, int line) {
    if (a.IsNumber() && b.IsNumber()) return a.AsNumber(line, "==") == b.AsNumber(line, "==");
    if (a.kind != b.kind) return false;
    switch (a.kind) {
      case Value::Kind::kNone: return true;
      case Value::Kind::kBool: return a.b == b.b;
      case Value::Kind::kString: return a.s == b.s;
      case Value::Kind::kList:
        if (a.list.size() != b.list.size()) return false;
        for (std::size_t k = 0; k < a.list.size(); ++k) {
          if (!Equal(a.list[k], b.list[k], line)) return false;
        }
        return true;
      default: return false;
    }
  }

  Value Eval(const Node& n) {
    switch (n.kind) {
      case Node::Kind::kLiteral: return n.literal;
      case Node::Kind::kVar: {
        auto it = vars_.find(n.name);
        if (it == vars_.end()) throw ScriptError(n.line, "variable '" + n.name + "' is not defined");
        return it->second;
      }
      case Node::Kind::kList: {
        std::vector<Value> items;
        for (const auto& c : n.children) items.push_back(Eval(*c));
        return Value::List(std::move(items));
      }
      case Node::Kind::kIndex: {
        const Value list = Eval(*n.children[0]);
        if (list.kind != Value::Kind::kList) throw ScriptError(n.line, "indexing a non-list");
        return list.list[Index(Eval(*n.children[1]), list.list.size(), n.line)];
      }
      case Node::Kind::kCall: {
        const std::size_t npos = n.children.size() - n.keywords.size();
        std::vector<Value> args;
        KeywordArgs kwargs;
        for (std::size_t k = 0; k < n.children.size(); ++k) {
          Value v = Eval(*n.children[k]);
          if (k < npos) {
            args.push_back(std::move(v));
          } else {
            kwargs.emplace_back(n.keywords[k - npos], std::move(v));
          }
        }
        return host_.Call(n.name, args, kwargs, n.line);
      }
      case Node::Kind::kUnary: {
        const Value v = Eval(*n.children[0]);
        if (n.name == "not") return Value::Bool(!Truth(v, n.line));
        if (v.kind == Value::Kind::kInt) return Value::Int(n.name == "-" ? -v.i : v.i);
        const double x = v.AsNumber(n.line, ("unary " + n.name).c_str());
        return Value::Float(n.name == "-" ? -x : x);
      }
      case Node::Kind::kBinary: {
        const std::string& op = n.name;
        if (op == "and" || op == "or") {
          const bool l = Truth(Eval(*n.children[0]), n.line);
          if (op == "and" && !l) return Value::Bool(false);
          if (op == "or" && l) return Value::Bool(true);
          return Value::Bool(Truth(Eval(*n.children[1]), n.line));
        }
        const Value a = Eval(*n.children[0]);
        const Value b = Eval(*n.children[1]);
        if (op == "==") return Value::Bool(Equal(a, b, n.line));
        if (op == "!=") return Value::Bool(!Equal(a, b, n.line));
        if (op == "+" && a.kind == Value::Kind::kString && b.kind == Value::Kind::kString) {
          return Value::String(a.s + b.s);
        }
        const double x = a.AsNumber(n.line, op.c_str());
        const double y = b.AsNumber(n.line, op.c_str());
        if (op == "<") return Value::Bool(x < y);
        if (op == "<=") return Value::Bool(x <= y);
        if (op == ">") return Value::Bool(x > y);
        if (op == ">=") return Value::Bool(x >= y);
        const bool ints = a.kind == Value::Kind::kInt && b.kind == Value::Kind::kInt;
        if (op == "+") return ints ? Value::Int(a.i + b.i) : Value::Float(x + y);
        if (op == "-") return ints ? Value::Int(a.i - b.i) : Value::Float(x - y);
        if (op == "*") return ints ? Value::Int(a.i * b.i) : Value::Float(x * y);
        if (op == "/") {
          if (y == 0.0) throw ScriptError(n.line, "division by zero");
          return Value::Float(x / y);
        }
        if (op == "%") {
          if (y == 0.0) throw ScriptError(n.line, "modulo by zero");
          return ints ? Value::Int(a.i % b.i) : Value::Float(std::fmod(x, y));
        }
        throw ScriptError(n.line, "unknown operator " + op);
      }
    }
    throw ScriptError(n.line, "bad expression");
  }

  ScriptHost& host_;
  std::map<std::string, Value> vars_;
};

}  // namespace

int BlockDepthChange(const std::string& raw) {
  const std::string l = Trim(StripComment(raw));
  if (l.empty()) return 0;
  if (l == "end") return -1;
  for (const char* kw : {"def", "sec", "while", "if", "thread", "for"}) {
    // With or without the ':' (a missing one is the parser's error to report, not a reason to
    // cut the program short).
    if (StartsWithWord(l, kw)) return 1;
  }
  return 0;
}

Program Program::Parse(const std::string& text) {
  std::vector<Line> lines;
  {
    std::istringstream is(text);
    std::string raw;
    int no = 0;
    while (std::getline(is, raw)) {
      ++no;
      if (raw.size() > 1024) throw ScriptError(no, "line longer than 1024 characters");
      for (char c : raw) {
        const auto u = static_cast<unsigned char>(c);
        if (u >= 0x80 || (u < 0x20 && c != '\t' && c != '\r')) {
          throw ScriptError(no, "non-ASCII or control character (code " + std::to_string(u) + ")");
        }
      }
      std::string t = Trim(StripComment(raw));
      if (!t.empty()) lines.push_back({no, t});
    }
  }
  if (lines.empty()) throw ScriptError(0, "empty program");
  Program prog;
  const Line first = lines.front();
  if (StartsWithWord(first.text, "def") || StartsWithWord(first.text, "sec")) {
    // def name():
    const auto toks = Lex(first.text, first.no);
    if (toks.size() != 6 || toks[1].kind != Token::Kind::kName || toks[2].text != "(" ||
        toks[3].text != ")" || toks[4].text != ":") {
      throw ScriptError(first.no, "program must start with 'def name():' (no parameters)");
    }
    prog.name_ = toks[1].text;
    StmtParser p(std::vector<Line>(lines.begin() + 1, lines.end()));
    std::string stop;
    auto body = std::make_shared<Block>(p.ParseBlock({"end", "elif", "else"}, &stop, 1));
    if (stop != "end") {
      throw ScriptError(stop.empty() ? lines.back().no : p.Current().no,
                        stop.empty() ? "program '" + prog.name_ + "' has no closing 'end'"
                                     : "'" + stop + "' without an 'if'");
    }
    if (Trim(p.Current().text) != "end") throw ScriptError(p.Current().no, "'end' must stand alone");
    p.Advance();
    if (!p.AtEnd()) throw ScriptError(p.Current().no, "text after the program's 'end'");
    prog.body_ = std::move(body);
  } else {
    // A single top-level statement, as the controller runs a one-line script.
    if (lines.size() != 1) {
      throw ScriptError(lines[1].no, "several top-level lines: wrap them in 'def name():' ... 'end'");
    }
    StmtParser p(lines);
    std::string stop;
    auto body = std::make_shared<Block>(p.ParseBlock({"end", "elif", "else"}, &stop, 1));
    if (!stop.empty()) throw ScriptError(first.no, "'" + stop + "' without a block");
    prog.name_ = "<line>";
    prog.body_ = std::move(body);
  }
  return prog;
}

void Program::Run(ScriptHost& host) const {
  Interpreter interp(host);
  interp.Exec(*body_);
}

}  // namespace pb::urscript
