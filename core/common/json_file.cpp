#include "core/common/json_file.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

namespace motorlab::json_file {

namespace {

// nlohmann's own DOM builder, told not to throw, with duplicate keys refused and the first
// syntax error kept with its position.
class StrictDom : public nlohmann::detail::json_sax_dom_parser<Json> {
 public:
  explicit StrictDom(Json& result) : json_sax_dom_parser(result, false) {}

  bool start_object(std::size_t n) {
    keys_.emplace_back();
    return json_sax_dom_parser::start_object(n);
  }
  bool end_object() {
    keys_.pop_back();
    return json_sax_dom_parser::end_object();
  }
  bool key(Json::string_t& k) {
    if (!keys_.back().insert(k).second) {
      error_ = "duplicate key '" + k + "'";
      return false;
    }
    return json_sax_dom_parser::key(k);
  }
  template <class Exception>
  bool parse_error(std::size_t position, const std::string& token, const Exception& e) {
    // "[json.exception.parse_error.101] parse error at line 3, column 5: syntax error ..."
    std::string what = e.what();
    if (const auto at = what.find("parse error at "); at != std::string::npos) {
      what = what.substr(at + 15);
    }
    error_ = what;
    return json_sax_dom_parser::parse_error(position, token, e);
  }
  const std::string& error() const { return error_; }

 private:
  std::vector<std::set<std::string>> keys_;
  std::string error_;
};

std::string numberText(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

// The first non-finite number in a document, as a key path (empty when there is none).
std::string nonFinite(const Json& j, const std::string& path) {
  if (j.is_number_float() && !std::isfinite(j.get<double>())) return path.empty() ? "(root)" : path;
  if (j.is_object()) {
    for (const auto& [k, v] : j.items()) {
      if (auto p = nonFinite(v, path.empty() ? k : path + "." + k); !p.empty()) return p;
    }
  } else if (j.is_array()) {
    for (std::size_t i = 0; i < j.size(); ++i) {
      if (auto p = nonFinite(j[i], path + "[" + std::to_string(i) + "]"); !p.empty()) return p;
    }
  }
  return {};
}

}  // namespace

Expected<Json> parse(const std::string& text) {
  // The two files a parser's "unexpected end of input" would misname.
  if (text.find_first_not_of(" \t\r\n") == std::string::npos)
    return makeError(ErrorCode::kParse, "the file is empty: no JSON in it");
  if (const auto nul = text.find('\0'); nul != std::string::npos) {
    return makeError(ErrorCode::kParse, "a NUL byte at offset " + std::to_string(nul) +
                                            ": a binary file, not JSON text");
  }
  Json doc;
  StrictDom dom(doc);
  const bool ok = Json::sax_parse(text, &dom, nlohmann::detail::input_format_t::json, true);
  if (!ok || dom.is_errored()) {
    return makeError(ErrorCode::kParse,
                     dom.error().empty() ? std::string("not valid JSON") : dom.error());
  }
  return doc;
}

Expected<Json> readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return makeError(ErrorCode::kIo, "cannot open the file for reading");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return makeError(ErrorCode::kIo, "read failed");
  return parse(text.str());
}

std::string dump(const Json& doc) {
  return doc.dump(2, ' ', false, Json::error_handler_t::replace) + "\n";
}

Error writeFile(const std::string& path, const Json& doc) {
  if (const std::string bad = nonFinite(doc, {}); !bad.empty()) {
    return makeError(ErrorCode::kNotFinite, bad + ": not a finite number, not written");
  }
  const std::string temporary = path + ".part";
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) return makeError(ErrorCode::kIo, "cannot open the file for writing");
    out << dump(doc);
    out.flush();
    if (!out) return makeError(ErrorCode::kIo, "write failed");
  }
  if (std::rename(temporary.c_str(), path.c_str()) != 0) {
    std::remove(temporary.c_str());
    return makeError(ErrorCode::kIo, "cannot replace the file");
  }
  return {};
}

std::string Range::text() const {
  const bool lo = std::isfinite(min), hi = std::isfinite(max);
  if (lo && hi) {
    return std::string("in ") + (minOpen ? "(" : "[") + numberText(min) + ", " + numberText(max) +
           "]";
  }
  if (lo) return (minOpen ? "> " : ">= ") + numberText(min);
  if (hi) return "<= " + numberText(max);
  return "any number";
}

std::string typeName(const Json& v) {
  switch (v.type()) {
    case Json::value_t::null:
      return "null";
    case Json::value_t::boolean:
      return "a boolean";
    case Json::value_t::number_integer:
    case Json::value_t::number_unsigned:
    case Json::value_t::number_float:
      return "a number";
    case Json::value_t::string:
      return "a string";
    case Json::value_t::array:
      return "an array";
    case Json::value_t::object:
      return "an object";
    default:
      return "an unsupported value";
  }
}

void Node::fail(const std::string& what) const {
  if (!problem_->ok()) return;
  problem_->message = path_.empty() ? what : path_ + ": " + what;
}

bool Node::expect(bool typeOk, const char* expected) const {
  if (!problem_->ok() || value_ == nullptr) return false;
  if (!typeOk) {
    fail(std::string("expected ") + expected + ", got " + typeName(*value_));
    return false;
  }
  return true;
}

std::string Node::child(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

bool Node::has(std::string_view key) const {
  return value_ != nullptr && value_->is_object() && value_->contains(key);
}

Node Node::get(std::string_view key) const {
  Node n = find(key);
  if (n.absent() && value_ != nullptr && value_->is_object()) n.fail("missing");
  return n;
}

Node Node::find(std::string_view key) const {
  if (!expect(value_ != nullptr && value_->is_object(), "an object")) {
    return Node(nullptr, *problem_, child(key));
  }
  const auto it = value_->find(key);
  return Node(it == value_->end() ? nullptr : &*it, *problem_, child(key));
}

std::size_t Node::size() const {
  return expect(value_ != nullptr && value_->is_array(), "an array") ? value_->size() : 0;
}

Node Node::at(std::size_t index) const {
  const std::string p = path_ + "[" + std::to_string(index) + "]";
  if (index >= size()) return Node(nullptr, *problem_, p);
  return Node(&(*value_)[index], *problem_, p);
}

double Node::number(const Range& range, double fallback) const {
  if (!expect(value_ != nullptr && value_->is_number(), "a number")) return fallback;
  const double v = value_->get<double>();
  if (!range.contains(v)) {
    fail(numberText(v) + " is out of range, allowed " + range.text());
    return fallback;
  }
  return v;
}

std::int64_t Node::integer(std::int64_t min, std::int64_t max, std::int64_t fallback) const {
  if (!expect(value_ != nullptr && value_->is_number(), "an integer")) return fallback;
  const double v = value_->get<double>();
  const std::string allowed =
      "allowed an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "]";
  if (v != std::floor(v)) {
    fail(numberText(v) + " is not an integer, " + allowed);
    return fallback;
  }
  if (v < static_cast<double>(min) || v > static_cast<double>(max)) {
    fail(numberText(v) + " is out of range, " + allowed);
    return fallback;
  }
  return value_->is_number_unsigned()  ? static_cast<std::int64_t>(value_->get<std::uint64_t>())
         : value_->is_number_integer() ? value_->get<std::int64_t>()
                                       : static_cast<std::int64_t>(v);
}

std::string Node::string(const std::string& fallback) const {
  if (!expect(value_ != nullptr && value_->is_string(), "a string")) return fallback;
  return value_->get<std::string>();
}

std::string Node::choice(std::initializer_list<std::string_view> allowed,
                         const std::string& fallback) const {
  if (value_ == nullptr) return fallback;
  const std::string s = string(fallback);
  if (!problem_->ok()) return fallback;
  std::string list;
  for (std::string_view a : allowed) {
    if (s == a) return s;
    list += (list.empty() ? "" : ", ") + std::string(a);
  }
  fail("'" + s + "' is not one of " + list);
  return fallback;
}

bool Node::boolean(bool fallback) const {
  if (!expect(value_ != nullptr && value_->is_boolean(), "true or false")) return fallback;
  return value_->get<bool>();
}

std::vector<double> Node::numbers(const Range& range) const {
  std::vector<double> out;
  const std::size_t n = size();
  for (std::size_t i = 0; i < n && problem_->ok(); ++i) out.push_back(at(i).number(range));
  return problem_->ok() ? out : std::vector<double>{};
}

std::vector<std::vector<double>> Node::matrix(int rows, int cols) const {
  std::vector<std::vector<double>> out;
  const std::size_t n = size();
  for (std::size_t r = 0; r < n && problem_->ok(); ++r) {
    out.push_back(at(r).numbers());
    if (problem_->ok() && out.back().size() != out.front().size()) {
      at(r).fail("has " + std::to_string(out.back().size()) + " columns, row 0 has " +
                 std::to_string(out.front().size()));
    }
  }
  if (!problem_->ok()) return {};
  const auto haveRows = static_cast<int>(out.size());
  const int haveCols = out.empty() ? (cols < 0 ? 0 : cols) : static_cast<int>(out[0].size());
  if ((rows >= 0 && haveRows != rows) || (cols >= 0 && haveCols != cols)) {
    fail("must be " + (rows >= 0 ? std::to_string(rows) : std::string("n")) + " x " +
         (cols >= 0 ? std::to_string(cols) : std::string("m")) + ", is " +
         std::to_string(haveRows) + " x " + std::to_string(haveCols));
    return {};
  }
  return out;
}

std::vector<std::string> Node::keys() const {
  std::vector<std::string> out;
  if (!expect(value_ != nullptr && value_->is_object(), "an object")) return out;
  for (const auto& [k, v] : value_->items()) out.push_back(k);
  return out;
}

std::vector<std::string> Node::unknownKeys(const std::vector<std::string_view>& keys) const {
  std::vector<std::string> unknown;
  if (!expect(value_ != nullptr && value_->is_object(), "an object")) return unknown;
  for (const auto& [k, v] : value_->items()) {
    bool known = false;
    for (std::string_view key : keys) known = known || k == key;
    if (!known) unknown.push_back(child(k));
  }
  return unknown;
}

void Node::onlyKeys(const std::vector<std::string_view>& keys) const {
  const std::vector<std::string> unknown = unknownKeys(keys);
  if (unknown.empty() || !problem_->ok()) return;
  std::string list;
  for (std::string_view k : keys) list += (list.empty() ? "" : ", ") + std::string(k);
  problem_->message = unknown.front() + ": unknown key (known: " + list + ")";
}

int formatVersion(const Node& root, std::string_view format, int newest) {
  const std::string f = root.get("format").string();
  if (root.json() != nullptr && root.has("format") && f != format) {
    root.get("format").fail("'" + f + "', expected '" + std::string(format) + "'");
    return 0;
  }
  const Node v = root.get("version");
  if (v.json() != nullptr && v.json()->is_number() && v.json()->get<double>() > newest) {
    v.fail(numberText(v.json()->get<double>()) + " is newer than this MotorLab reads (" +
           std::to_string(newest) + "): update MotorLab");
    return 0;
  }
  return static_cast<int>(v.integer(1, newest));
}

}  // namespace motorlab::json_file
