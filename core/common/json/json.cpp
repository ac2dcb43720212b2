#include "core/common/json/json.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <iterator>
#include <sstream>
#include <system_error>

namespace motorlab::json {

const char* typeName(Type type) {
  switch (type) {
    case Type::kNull:
      return "null";
    case Type::kBool:
      return "bool";
    case Type::kNumber:
      return "number";
    case Type::kString:
      return "string";
    case Type::kArray:
      return "array";
    case Type::kObject:
      return "object";
  }
  return "unknown";
}

std::string Error::toString() const {
  std::string out;
  if (!source.empty()) out += source + ":";
  if (line > 0) {
    out += std::to_string(line) + ":" + std::to_string(column) + ":";
  } else if (!path.empty()) {
    out += path + ":";
  }
  if (!out.empty()) out += " ";
  return out + what;
}

// ---- Value ------------------------------------------------------------------------------------

Value Value::numbers(const std::vector<double>& xs) {
  Array a;
  a.reserve(xs.size());
  for (double x : xs) a.emplace_back(x);
  return Value(std::move(a));
}

std::size_t Value::size() const {
  if (type_ == Type::kArray) return array_.size();
  if (type_ == Type::kObject) return object_.size();
  return 0;
}

const Value* Value::find(std::string_view key) const {
  if (type_ != Type::kObject) return nullptr;
  for (const Member& m : object_) {
    if (m.key == key) return &m.value;
  }
  return nullptr;
}

Value* Value::find(std::string_view key) {
  return const_cast<Value*>(static_cast<const Value*>(this)->find(key));
}

Value& Value::set(std::string_view key, Value value) {
  if (type_ == Type::kNull) type_ = Type::kObject;
  if (Value* existing = find(key)) {
    *existing = std::move(value);
    return *existing;
  }
  object_.push_back(Member{std::string(key), std::move(value)});
  return object_.back().value;
}

Value& Value::push(Value value) {
  if (type_ == Type::kNull) type_ = Type::kArray;
  array_.push_back(std::move(value));
  return array_.back();
}

bool operator==(const Value& a, const Value& b) {
  if (a.type_ != b.type_) return false;
  switch (a.type_) {
    case Type::kNull:
      return true;
    case Type::kBool:
      return a.bool_ == b.bool_;
    case Type::kNumber:
      return a.number_ == b.number_;
    case Type::kString:
      return a.string_ == b.string_;
    case Type::kArray:
      return a.array_ == b.array_;
    case Type::kObject:
      return a.object_ == b.object_;
  }
  return false;
}

// ---- Parser -----------------------------------------------------------------------------------

namespace {

constexpr std::uint32_t kMaxCodePoint = 0x10FFFF;
constexpr std::uint32_t kHighSurrogateFirst = 0xD800;
constexpr std::uint32_t kLowSurrogateFirst = 0xDC00;
constexpr std::uint32_t kSurrogateLast = 0xDFFF;

void appendUtf8(std::string& out, std::uint32_t cp) {
  if (cp < 0x80) {
    out += static_cast<char>(cp);
  } else if (cp < 0x800) {
    out += static_cast<char>(0xC0 | (cp >> 6));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else if (cp < 0x10000) {
    out += static_cast<char>(0xE0 | (cp >> 12));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else {
    out += static_cast<char>(0xF0 | (cp >> 18));
    out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  }
}

class Parser {
 public:
  explicit Parser(std::string_view text) : text_(text) {}

  Expected<Value> run() {
    Value root;
    skipSpace();
    if (!parseValue(root, 0)) return error_;
    skipSpace();
    if (pos_ != text_.size()) return fail("expected end of input after the document");
    return root;
  }

 private:
  bool atEnd() const { return pos_ >= text_.size(); }
  unsigned char peek() const { return static_cast<unsigned char>(text_[pos_]); }

  void skipSpace() {
    while (!atEnd()) {
      const char c = text_[pos_];
      if (c != ' ' && c != '\t' && c != '\n' && c != '\r') break;
      ++pos_;
    }
  }

  // Records an error at the current position (or `at`) and returns false.
  bool failAt(std::size_t at, std::string what) {
    int line = 1;
    int column = 1;
    for (std::size_t i = 0; i < at && i < text_.size(); ++i) {
      const auto c = static_cast<unsigned char>(text_[i]);
      if (c == '\n') {
        ++line;
        column = 1;
      } else if ((c & 0xC0) != 0x80) {  // continuation bytes do not start a character
        ++column;
      }
    }
    error_ = Error{std::move(what), {}, line, column, {}};
    return false;
  }
  Error fail(std::string what) {
    failAt(pos_, std::move(what));
    return error_;
  }
  bool failHere(std::string what) { return failAt(pos_, std::move(what)); }

  bool literal(std::string_view word) {
    if (text_.substr(pos_, word.size()) != word) {
      return failHere("expected a value (null, true, false, number, string, array or object)");
    }
    pos_ += word.size();
    return true;
  }

  bool parseValue(Value& out, int depth) {
    if (atEnd()) return failHere("expected a value, found end of input");
    switch (peek()) {
      case 'n':
        if (!literal("null")) return false;
        out = Value();
        return true;
      case 't':
        if (!literal("true")) return false;
        out = Value(true);
        return true;
      case 'f':
        if (!literal("false")) return false;
        out = Value(false);
        return true;
      case '"': {
        std::string s;
        if (!parseString(s)) return false;
        out = Value(std::move(s));
        return true;
      }
      case '[':
        return parseArray(out, depth + 1);
      case '{':
        return parseObject(out, depth + 1);
      default:
        if (peek() == '-' || (peek() >= '0' && peek() <= '9')) return parseNumber(out);
        return failHere("expected a value (null, true, false, number, string, array or object)");
    }
  }

  bool isDigit() const { return !atEnd() && peek() >= '0' && peek() <= '9'; }

  bool parseNumber(Value& out) {
    const std::size_t start = pos_;
    bool negative = false;
    if (peek() == '-') {
      negative = true;
      ++pos_;
    }
    if (!isDigit()) return failHere("expected a digit");
    if (peek() == '0') {
      ++pos_;
      if (isDigit()) return failHere("leading zeros are not allowed in a number");
    } else {
      while (isDigit()) ++pos_;
    }
    if (!atEnd() && peek() == '.') {
      ++pos_;
      if (!isDigit()) return failHere("expected a digit after the decimal point");
      while (isDigit()) ++pos_;
    }
    long exponent = 0;
    if (!atEnd() && (peek() == 'e' || peek() == 'E')) {
      ++pos_;
      bool negExp = false;
      if (!atEnd() && (peek() == '+' || peek() == '-')) {
        negExp = peek() == '-';
        ++pos_;
      }
      if (!isDigit()) return failHere("expected a digit in the exponent");
      while (isDigit()) {
        if (exponent < 100000) exponent = exponent * 10 + (peek() - '0');
        ++pos_;
      }
      if (negExp) exponent = -exponent;
    }
    const char* first = text_.data() + start;
    const char* last = text_.data() + pos_;
    double value = 0.0;
    const auto [ptr, ec] = std::from_chars(first, last, value);
    if (ec == std::errc::result_out_of_range) {
      // Tell underflow (a valid number that is zero in double) from overflow: the decimal
      // place of the first significant digit plus the exponent gives the magnitude.
      const char* mantissa = first + (negative ? 1 : 0);
      long intDigits = 0;
      while (mantissa + intDigits < last && mantissa[intDigits] >= '0' &&
             mantissa[intDigits] <= '9') {
        ++intDigits;
      }
      long place = 0;  // 10^place is the first non-zero digit's weight
      bool found = false;
      long fraction = 0;
      for (const char* p = mantissa; p < last && *p != 'e' && *p != 'E' && !found; ++p) {
        if (*p == '.') continue;
        const bool inInteger = p < mantissa + intDigits;
        if (!inInteger) ++fraction;
        if (*p != '0') {
          found = true;
          place = inInteger ? intDigits - 1 - static_cast<long>(p - mantissa) : -fraction;
        }
      }
      if (found && place + exponent < 0) {
        value = negative ? -0.0 : 0.0;
      } else {
        return failAt(start, "number out of range for a double");
      }
    } else if (ec != std::errc() || ptr != last) {
      return failAt(start, "malformed number");
    }
    out = Value(value);
    return true;
  }

  bool parseHex4(std::uint32_t& cp) {
    if (text_.size() - pos_ < 4) return failHere("expected 4 hex digits after \\u");
    cp = 0;
    for (int i = 0; i < 4; ++i) {
      const char c = text_[pos_];
      std::uint32_t d = 0;
      if (c >= '0' && c <= '9') {
        d = static_cast<std::uint32_t>(c - '0');
      } else if (c >= 'a' && c <= 'f') {
        d = static_cast<std::uint32_t>(c - 'a' + 10);
      } else if (c >= 'A' && c <= 'F') {
        d = static_cast<std::uint32_t>(c - 'A' + 10);
      } else {
        return failHere("expected 4 hex digits after \\u");
      }
      cp = cp * 16 + d;
      ++pos_;
    }
    return true;
  }

  // Validates one raw UTF-8 sequence starting at pos_ and appends it.
  bool copyUtf8(std::string& out) {
    const unsigned char lead = peek();
    int extra = 0;
    std::uint32_t cp = 0;
    std::uint32_t minimum = 0;
    if (lead >= 0xC2 && lead <= 0xDF) {
      extra = 1;
      cp = lead & 0x1Fu;
      minimum = 0x80;
    } else if (lead >= 0xE0 && lead <= 0xEF) {
      extra = 2;
      cp = lead & 0x0Fu;
      minimum = 0x800;
    } else if (lead >= 0xF0 && lead <= 0xF4) {
      extra = 3;
      cp = lead & 0x07u;
      minimum = 0x10000;
    } else {
      return failHere("invalid UTF-8 in string");
    }
    if (text_.size() - pos_ <= static_cast<std::size_t>(extra)) {
      return failHere("invalid UTF-8 in string (truncated sequence)");
    }
    for (int i = 1; i <= extra; ++i) {
      const auto c = static_cast<unsigned char>(text_[pos_ + static_cast<std::size_t>(i)]);
      if ((c & 0xC0) != 0x80) return failHere("invalid UTF-8 in string");
      cp = (cp << 6) | (c & 0x3Fu);
    }
    if (cp < minimum || cp > kMaxCodePoint || (cp >= kHighSurrogateFirst && cp <= kSurrogateLast)) {
      return failHere("invalid UTF-8 in string (overlong, surrogate or out of range)");
    }
    out.append(text_.substr(pos_, static_cast<std::size_t>(extra) + 1));
    pos_ += static_cast<std::size_t>(extra) + 1;
    return true;
  }

  bool parseString(std::string& out) {
    const std::size_t open = pos_;
    ++pos_;  // opening quote
    while (true) {
      if (atEnd()) return failAt(open, "unterminated string");
      const unsigned char c = peek();
      if (c == '"') {
        ++pos_;
        return true;
      }
      if (c < 0x20) return failHere("control character in string (must be escaped)");
      if (c >= 0x80) {
        if (!copyUtf8(out)) return false;
        continue;
      }
      if (c != '\\') {
        out += static_cast<char>(c);
        ++pos_;
        continue;
      }
      ++pos_;
      if (atEnd()) return failAt(open, "unterminated string");
      const char e = text_[pos_];
      ++pos_;
      switch (e) {
        case '"':
          out += '"';
          break;
        case '\\':
          out += '\\';
          break;
        case '/':
          out += '/';
          break;
        case 'b':
          out += '\b';
          break;
        case 'f':
          out += '\f';
          break;
        case 'n':
          out += '\n';
          break;
        case 'r':
          out += '\r';
          break;
        case 't':
          out += '\t';
          break;
        case 'u': {
          const std::size_t escapeAt = pos_ - 2;
          std::uint32_t cp = 0;
          if (!parseHex4(cp)) return false;
          if (cp >= kLowSurrogateFirst && cp <= kSurrogateLast) {
            return failAt(escapeAt, "unpaired low surrogate in \\u escape");
          }
          if (cp >= kHighSurrogateFirst && cp < kLowSurrogateFirst) {
            if (text_.substr(pos_, 2) != "\\u") {
              return failAt(escapeAt, "high surrogate not followed by a low surrogate");
            }
            pos_ += 2;
            std::uint32_t low = 0;
            if (!parseHex4(low)) return false;
            if (low < kLowSurrogateFirst || low > kSurrogateLast) {
              return failAt(escapeAt, "high surrogate not followed by a low surrogate");
            }
            cp = 0x10000 + ((cp - kHighSurrogateFirst) << 10) + (low - kLowSurrogateFirst);
          }
          appendUtf8(out, cp);
          break;
        }
        default:
          return failAt(pos_ - 2,
                        "invalid escape (expected one of \\\" \\\\ \\/ \\b \\f \\n \\r \\t \\u)");
      }
    }
  }

  bool parseArray(Value& out, int depth) {
    if (depth > kMaxDepth) return failHere("nesting deeper than " + std::to_string(kMaxDepth));
    ++pos_;  // '['
    Value::Array items;
    skipSpace();
    if (!atEnd() && peek() == ']') {
      ++pos_;
      out = Value(std::move(items));
      return true;
    }
    while (true) {
      skipSpace();
      if (!atEnd() && peek() == ']') return failHere("expected a value (trailing comma in array)");
      Value item;
      if (!parseValue(item, depth)) return false;
      items.push_back(std::move(item));
      skipSpace();
      if (atEnd())
        return failHere("expected ',' or ']' after an array element, found end of input");
      if (peek() == ',') {
        ++pos_;
        continue;
      }
      if (peek() == ']') {
        ++pos_;
        out = Value(std::move(items));
        return true;
      }
      return failHere("expected ',' or ']' after an array element");
    }
  }

  bool parseObject(Value& out, int depth) {
    if (depth > kMaxDepth) return failHere("nesting deeper than " + std::to_string(kMaxDepth));
    ++pos_;  // '{'
    Value::Object members;
    skipSpace();
    if (!atEnd() && peek() == '}') {
      ++pos_;
      out = Value(std::move(members));
      return true;
    }
    while (true) {
      skipSpace();
      if (atEnd() || peek() != '"') {
        if (!atEnd() && peek() == '}')
          return failHere("expected a string key (trailing comma in object)");
        return failHere("expected a string key");
      }
      const std::size_t keyAt = pos_;
      std::string key;
      if (!parseString(key)) return false;
      for (const Member& m : members) {
        if (m.key == key) return failAt(keyAt, "duplicate key \"" + key + "\"");
      }
      skipSpace();
      if (atEnd() || peek() != ':') return failHere("expected ':' after an object key");
      ++pos_;
      skipSpace();
      Value value;
      if (!parseValue(value, depth)) return false;
      members.push_back(Member{std::move(key), std::move(value)});
      skipSpace();
      if (atEnd())
        return failHere("expected ',' or '}' after an object member, found end of input");
      if (peek() == ',') {
        ++pos_;
        continue;
      }
      if (peek() == '}') {
        ++pos_;
        out = Value(std::move(members));
        return true;
      }
      return failHere("expected ',' or '}' after an object member");
    }
  }

  std::string_view text_;
  std::size_t pos_ = 0;
  Error error_;
};

}  // namespace

Expected<Value> parse(std::string_view text) { return Parser(text).run(); }

Expected<Value> parseFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error{"cannot open file for reading", {}, 0, 0, path};
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return Error{"read error", {}, 0, 0, path};
  auto result = parse(text);
  if (!result.ok()) {
    Error e = result.error();
    e.source = path;
    return e;
  }
  return result;
}

// ---- Writer -----------------------------------------------------------------------------------

std::string formatNumber(double x) {
  // std::to_chars without a format gives the shortest text that round-trips exactly.
  char buf[64];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof(buf), x);
  if (ec != std::errc()) return "null";  // cannot happen for a finite double in 64 chars
  return std::string(buf, end);
}

namespace {

void writeString(std::string& out, const std::string& s) {
  static constexpr char kHex[] = "0123456789abcdef";
  out += '"';
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\b':
        out += "\\b";
        break;
      case '\f':
        out += "\\f";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (c < 0x20) {
          out += "\\u00";
          out += kHex[c >> 4];
          out += kHex[c & 0xF];
        } else {
          out += ch;
        }
    }
  }
  out += '"';
}

bool isScalar(const Value& v) { return !v.isArray() && !v.isObject(); }

class Writer {
 public:
  explicit Writer(const WriteOptions& options) : indent_(options.indent) {}

  bool write(const Value& v, int level, const std::string& path) {
    switch (v.type()) {
      case Type::kNull:
        out_ += "null";
        return true;
      case Type::kBool:
        out_ += v.asBool() ? "true" : "false";
        return true;
      case Type::kNumber:
        if (!std::isfinite(v.asNumber())) {
          error_ = Error{"non-finite number cannot be written as JSON", path, 0, 0, {}};
          return false;
        }
        out_ += formatNumber(v.asNumber());
        return true;
      case Type::kString:
        writeString(out_, v.asString());
        return true;
      case Type::kArray:
        return writeArray(v, level, path);
      case Type::kObject:
        return writeObject(v, level, path);
    }
    return false;
  }

  std::string& out() { return out_; }
  const Error& error() const { return error_; }
  bool pretty() const { return indent_ >= 0; }

 private:
  void newline(int level) {
    if (!pretty()) return;
    out_ += '\n';
    out_.append(static_cast<std::size_t>(level * indent_), ' ');
  }

  bool writeArray(const Value& v, int level, const std::string& path) {
    const auto& items = v.asArray();
    if (items.empty()) {
      out_ += "[]";
      return true;
    }
    bool allScalar = true;
    for (const Value& item : items) allScalar = allScalar && isScalar(item);
    out_ += '[';
    for (std::size_t i = 0; i < items.size(); ++i) {
      if (i > 0) out_ += ',';
      if (allScalar) {
        if (i > 0 && pretty()) out_ += ' ';
      } else {
        newline(level + 1);
      }
      if (!write(items[i], level + 1, path + "[" + std::to_string(i) + "]")) return false;
    }
    if (!allScalar) newline(level);
    out_ += ']';
    return true;
  }

  bool writeObject(const Value& v, int level, const std::string& path) {
    const auto& members = v.asObject();
    if (members.empty()) {
      out_ += "{}";
      return true;
    }
    out_ += '{';
    for (std::size_t i = 0; i < members.size(); ++i) {
      if (i > 0) out_ += ',';
      newline(level + 1);
      writeString(out_, members[i].key);
      out_ += pretty() ? ": " : ":";
      const std::string child = path.empty() ? members[i].key : path + "." + members[i].key;
      if (!write(members[i].value, level + 1, child)) return false;
    }
    newline(level);
    out_ += '}';
    return true;
  }

  int indent_;
  std::string out_;
  Error error_;
};

}  // namespace

Expected<std::string> write(const Value& value, const WriteOptions& options) {
  Writer w(options);
  if (!w.write(value, 0, "")) return w.error();
  if (w.pretty()) w.out() += '\n';
  return std::move(w.out());
}

Expected<void> writeFile(const std::string& path, const Value& value, const WriteOptions& options) {
  auto text = write(value, options);
  if (!text.ok()) {
    Error e = text.error();
    e.source = path;
    return e;
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return Error{"cannot open file for writing", {}, 0, 0, path};
  out << text.value();
  out.close();
  if (!out) return Error{"write error", {}, 0, 0, path};
  return {};
}

// ---- Node -------------------------------------------------------------------------------------

namespace {

// One step of a path: a key, or an index when isIndex.
struct Step {
  std::string_view key;
  std::size_t index = 0;
  bool isIndex = false;
};

// Splits "a.b[2][0].c" into steps; false on a malformed path (a caller bug, reported as such).
bool splitPath(std::string_view path, std::vector<Step>& steps) {
  std::size_t i = 0;
  while (i < path.size()) {
    if (path[i] == '[') {
      const std::size_t close = path.find(']', i);
      if (close == std::string_view::npos || close == i + 1) return false;
      std::size_t index = 0;
      const auto [p, ec] = std::from_chars(path.data() + i + 1, path.data() + close, index);
      if (ec != std::errc() || p != path.data() + close) return false;
      steps.push_back(Step{{}, index, true});
      i = close + 1;
      if (i < path.size() && path[i] == '.') ++i;
      continue;
    }
    std::size_t end = i;
    while (end < path.size() && path[end] != '.' && path[end] != '[') ++end;
    if (end == i) return false;
    steps.push_back(Step{path.substr(i, end - i), 0, false});
    i = end;
    if (i < path.size() && path[i] == '.') {
      ++i;
      if (i == path.size()) return false;
    }
  }
  return !steps.empty();
}

std::string joinKey(const std::string& base, std::string_view key) {
  return base.empty() ? std::string(key) : base + "." + std::string(key);
}

std::string article(Type t) {
  return (t == Type::kArray || t == Type::kObject) ? std::string("an ") + typeName(t)
                                                   : std::string("a ") + typeName(t);
}

}  // namespace

Node::Node() {
  static const Value kNullValue;
  value_ = &kNullValue;
}

Error Node::error(std::string what) const { return Error{std::move(what), path_, 0, 0, {}}; }

Expected<Node> Node::at(std::size_t index) const {
  if (!value_->isArray()) return error("expected an array, got " + article(value_->type()));
  const std::string childPath = path_ + "[" + std::to_string(index) + "]";
  if (index >= value_->size()) {
    return Error{
        "missing (array has " + std::to_string(value_->size()) + " elements)", childPath, 0, 0, {}};
  }
  return Node(value_->asArray()[index], childPath);
}

Expected<Node> Node::get(std::string_view path) const {
  std::vector<Step> steps;
  if (!splitPath(path, steps)) return error("malformed lookup path \"" + std::string(path) + "\"");
  Node node = *this;
  for (const Step& step : steps) {
    if (step.isIndex) {
      auto next = node.at(step.index);
      if (!next.ok()) return next.error();
      node = next.value();
      continue;
    }
    if (!node.value_->isObject()) {
      return node.error("expected an object, got " + article(node.value_->type()));
    }
    const Value* child = node.value_->find(step.key);
    const std::string childPath = joinKey(node.path_, step.key);
    if (child == nullptr) return Error{"missing", childPath, 0, 0, {}};
    node = Node(*child, childPath);
  }
  return node;
}

bool Node::has(std::string_view path) const { return get(path).ok(); }

Expected<double> Node::number() const {
  if (!value_->isNumber()) return error("expected a number, got " + article(value_->type()));
  return value_->asNumber();
}

Expected<std::int64_t> Node::integer() const {
  constexpr double kMaxExactInteger = 9007199254740992.0;  // 2^53: doubles are exact up to here
  if (!value_->isNumber()) return error("expected an integer, got " + article(value_->type()));
  const double x = value_->asNumber();
  if (std::trunc(x) != x || std::fabs(x) > kMaxExactInteger) return error("expected an integer");
  return static_cast<std::int64_t>(x);
}

Expected<bool> Node::boolean() const {
  if (!value_->isBool()) return error("expected a bool, got " + article(value_->type()));
  return value_->asBool();
}

Expected<std::string> Node::string() const {
  if (!value_->isString()) return error("expected a string, got " + article(value_->type()));
  return value_->asString();
}

Expected<std::vector<double>> Node::numbers() const {
  if (!value_->isArray()) {
    return error("expected an array of numbers, got " + article(value_->type()));
  }
  std::vector<double> out;
  out.reserve(value_->size());
  for (std::size_t i = 0; i < value_->size(); ++i) {
    auto x = Node(value_->asArray()[i], path_ + "[" + std::to_string(i) + "]").number();
    if (!x.ok()) return x.error();
    out.push_back(x.value());
  }
  return out;
}

Expected<std::vector<std::vector<double>>> Node::matrix() const {
  if (!value_->isArray()) {
    return error("expected a matrix (array of rows), got " + article(value_->type()));
  }
  std::vector<std::vector<double>> rows;
  for (std::size_t i = 0; i < value_->size(); ++i) {
    auto row = Node(value_->asArray()[i], path_ + "[" + std::to_string(i) + "]").numbers();
    if (!row.ok()) return row.error();
    if (!rows.empty() && row.value().size() != rows.front().size()) {
      return Error{"row has " + std::to_string(row.value().size()) + " columns, expected " +
                       std::to_string(rows.front().size()),
                   path_ + "[" + std::to_string(i) + "]",
                   0,
                   0,
                   {}};
    }
    rows.push_back(std::move(row).value());
  }
  return rows;
}

Expected<double> Node::number(std::string_view path) const {
  auto n = get(path);
  if (!n.ok()) return n.error();
  return n.value().number();
}

Expected<std::int64_t> Node::integer(std::string_view path) const {
  auto n = get(path);
  if (!n.ok()) return n.error();
  return n.value().integer();
}

Expected<bool> Node::boolean(std::string_view path) const {
  auto n = get(path);
  if (!n.ok()) return n.error();
  return n.value().boolean();
}

Expected<std::string> Node::string(std::string_view path) const {
  auto n = get(path);
  if (!n.ok()) return n.error();
  return n.value().string();
}

namespace {
// get() failed only because something on the path is absent (not because of a wrong type).
bool isMissing(const Error& e) { return e.what.rfind("missing", 0) == 0; }
}  // namespace

Expected<double> Node::numberOr(std::string_view path, double fallback) const {
  auto n = get(path);
  if (!n.ok()) return isMissing(n.error()) ? Expected<double>(fallback) : n.error();
  return n.value().number();
}

Expected<std::int64_t> Node::integerOr(std::string_view path, std::int64_t fallback) const {
  auto n = get(path);
  if (!n.ok()) return isMissing(n.error()) ? Expected<std::int64_t>(fallback) : n.error();
  return n.value().integer();
}

Expected<bool> Node::booleanOr(std::string_view path, bool fallback) const {
  auto n = get(path);
  if (!n.ok()) return isMissing(n.error()) ? Expected<bool>(fallback) : n.error();
  return n.value().boolean();
}

Expected<std::string> Node::stringOr(std::string_view path, std::string fallback) const {
  auto n = get(path);
  if (!n.ok()) {
    return isMissing(n.error()) ? Expected<std::string>(std::move(fallback)) : n.error();
  }
  return n.value().string();
}

std::vector<std::string> Node::unknownKeys(const std::vector<std::string_view>& known) const {
  std::vector<std::string> out;
  if (!value_->isObject()) return out;
  for (const Member& m : value_->asObject()) {
    bool isKnown = false;
    for (std::string_view k : known) isKnown = isKnown || (k == m.key);
    if (!isKnown) out.push_back(joinKey(path_, m.key));
  }
  return out;
}

}  // namespace motorlab::json
