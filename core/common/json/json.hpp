// A small strict JSON (RFC 8259) DOM for host-only files: model files, plant presets, configs.
// No exceptions, no Qt. Parse errors are values that name the line, column and what was
// expected; typed lookups name the key path ("plant.R: expected a number").
//
// Strict means: no comments, no trailing commas, no NaN/Infinity, no leading zeros, no control
// characters or invalid UTF-8 inside strings, no duplicate keys, one document per text.
// Objects keep their key order, so a file read and written again keeps its layout.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

namespace motorlab::json {

enum class Type : std::uint8_t { kNull, kBool, kNumber, kString, kArray, kObject };

// Stable lower-case name of a type ("number", "object"), for messages.
const char* typeName(Type type);

// What went wrong and where: a parse error has a 1-based line/column, a lookup error a path.
struct Error {
  std::string what;    // e.g. "expected ':' after an object key", "expected a number"
  std::string path;    // key path of a lookup error, e.g. "plant.R" or "A[2][0]"
  int line = 0;        // 1-based; 0 when the error is not about a text position
  int column = 0;      // 1-based, counted in characters (UTF-8 code points)
  std::string source;  // optional file name

  // "file.json:3:14: expected ..." / "plant.R: expected a number" / "expected ...".
  std::string toString() const;
};

// A value or an Error, host-side (std::string messages).
template <typename T>
class [[nodiscard]] Expected {
 public:
  Expected(T value) : value_(std::move(value)), ok_(true) {}  // NOLINT(google-explicit-constructor)
  Expected(Error error)
      : error_(std::move(error)), ok_(false) {}  // NOLINT(google-explicit-constructor)

  bool ok() const { return ok_; }
  explicit operator bool() const { return ok_; }
  const T& value() const& { return value_; }
  T& value() & { return value_; }
  T&& value() && { return std::move(value_); }
  const T& operator*() const& { return value_; }
  const T* operator->() const { return &value_; }
  const Error& error() const { return error_; }

 private:
  T value_{};
  Error error_{};
  bool ok_ = false;
};

template <>
class [[nodiscard]] Expected<void> {
 public:
  Expected() = default;
  Expected(Error error)
      : error_(std::move(error)), ok_(false) {}  // NOLINT(google-explicit-constructor)
  bool ok() const { return ok_; }
  explicit operator bool() const { return ok_; }
  const Error& error() const { return error_; }

 private:
  Error error_{};
  bool ok_ = true;
};

struct Member;

class Value {
 public:
  using Array = std::vector<Value>;
  using Object = std::vector<Member>;  // in insertion (file) order

  // Constructors and special members are defined after Member (below): a vector of an
  // incomplete type may be declared here but not yet built or destroyed.
  Value();                // null
  Value(std::nullptr_t);  // NOLINT(google-explicit-constructor)
  Value(bool b);          // NOLINT(google-explicit-constructor)
  Value(double d);        // NOLINT(google-explicit-constructor)
  // Any other arithmetic type (int, std::size_t, float, ...) is stored as a double; integers
  // beyond 2^53 lose precision.
  template <typename N>
  requires(std::is_arithmetic_v<N> && !std::is_same_v<N, bool> && !std::is_same_v<N, double>)
      Value(N n)
      : Value(static_cast<double>(n)) {}  // NOLINT(google-explicit-constructor)
  Value(std::string s);                   // NOLINT(google-explicit-constructor)
  Value(const char* s);                   // NOLINT(google-explicit-constructor)
  Value(std::string_view s);              // NOLINT(google-explicit-constructor)
  Value(Array a);                         // NOLINT(google-explicit-constructor)
  Value(Object o);                        // NOLINT(google-explicit-constructor)
  Value(const Value&);
  Value(Value&&) noexcept;
  Value& operator=(const Value&);
  Value& operator=(Value&&) noexcept;
  ~Value();

  static Value array();   // an empty array
  static Value object();  // an empty object
  // An array of numbers, e.g. a matrix row.
  static Value numbers(const std::vector<double>& xs);

  Type type() const { return type_; }
  bool isNull() const { return type_ == Type::kNull; }
  bool isBool() const { return type_ == Type::kBool; }
  bool isNumber() const { return type_ == Type::kNumber; }
  bool isString() const { return type_ == Type::kString; }
  bool isArray() const { return type_ == Type::kArray; }
  bool isObject() const { return type_ == Type::kObject; }

  // Unchecked accessors: the caller has checked the type (a wrong type gives false, 0, "" or
  // an empty container, never undefined behaviour).
  bool asBool() const { return type_ == Type::kBool && bool_; }
  double asNumber() const { return type_ == Type::kNumber ? number_ : 0.0; }
  const std::string& asString() const { return string_; }
  const Array& asArray() const { return array_; }
  Array& asArray() { return array_; }
  const Object& asObject() const { return object_; }
  Object& asObject() { return object_; }

  // Elements of an array or members of an object; 0 for scalars.
  std::size_t size() const;

  // Object member by key, nullptr if absent or not an object.
  const Value* find(std::string_view key) const;
  Value* find(std::string_view key);
  // Replaces the member's value if the key exists, else appends it; turns null into an object.
  Value& set(std::string_view key, Value value);
  // Appends to an array; turns null into an array.
  Value& push(Value value);

  friend bool operator==(const Value& a, const Value& b);

 private:
  Type type_ = Type::kNull;
  bool bool_ = false;
  double number_ = 0.0;
  std::string string_;
  Array array_;
  Object object_;
};

struct Member {
  std::string key;
  Value value;
  friend bool operator==(const Member& a, const Member& b) = default;
};

inline Value::Value() = default;
inline Value::Value(std::nullptr_t) {}
inline Value::Value(bool b) : type_(Type::kBool), bool_(b) {}
inline Value::Value(double d) : type_(Type::kNumber), number_(d) {}
inline Value::Value(std::string s) : type_(Type::kString), string_(std::move(s)) {}
inline Value::Value(const char* s) : Value(std::string(s)) {}
inline Value::Value(std::string_view s) : Value(std::string(s)) {}
inline Value::Value(Array a) : type_(Type::kArray), array_(std::move(a)) {}
inline Value::Value(Object o) : type_(Type::kObject), object_(std::move(o)) {}
inline Value::Value(const Value&) = default;
inline Value::Value(Value&&) noexcept = default;
inline Value& Value::operator=(const Value&) = default;
inline Value& Value::operator=(Value&&) noexcept = default;
inline Value::~Value() = default;
inline Value Value::array() { return Value(Array{}); }
inline Value Value::object() { return Value(Object{}); }

// ---- Parsing ------------------------------------------------------------------------------

inline constexpr int kMaxDepth = 128;  // nesting limit, keeps the recursive parser's stack bounded

[[nodiscard]] Expected<Value> parse(std::string_view text);
// Reads and parses a file; errors carry the file name in Error::source.
[[nodiscard]] Expected<Value> parseFile(const std::string& path);

// ---- Writing ------------------------------------------------------------------------------

struct WriteOptions {
  int indent = 2;  // spaces per level; < 0 writes compact text with no whitespace at all
};

// Stable text: members in order, numbers in the shortest form that reads back to the same
// double, arrays holding only scalars on one line (matrix rows stay readable), a final newline
// when pretty. Fails on a non-finite number (JSON has none), naming its path.
[[nodiscard]] Expected<std::string> write(const Value& value, const WriteOptions& options = {});
[[nodiscard]] Expected<void> writeFile(const std::string& path, const Value& value,
                                       const WriteOptions& options = {});

// The shortest decimal text that parses back to exactly `x` (finite x only).
std::string formatNumber(double x);

// ---- Typed lookup with key paths ------------------------------------------------------------

// A read-only view of a value that knows its key path, so every error names where it is:
//   json::Node root(doc);
//   auto r = root.number("plant.R");   // !r.ok(): r.error().toString() == "plant.R: missing"
// Paths are dotted keys with optional indices: "plant.R", "model.A[1][0]".
// A Node points into its document: the Value it was made from must outlive it.
class Node {
 public:
  Node();  // a null value at the root
  explicit Node(const Value& value, std::string path = {})
      : value_(&value), path_(std::move(path)) {}

  const Value& value() const { return *value_; }
  const std::string& path() const { return path_; }

  // Whether the (relative) path exists.
  bool has(std::string_view path) const;
  // The node at a relative path; "x.y: missing" / "x: expected an object" when absent.
  [[nodiscard]] Expected<Node> get(std::string_view path) const;
  [[nodiscard]] Expected<Node> at(std::size_t index) const;

  // This node as a typed value.
  [[nodiscard]] Expected<double> number() const;
  // A number with no fractional part, |x| <= 2^53.
  [[nodiscard]] Expected<std::int64_t> integer() const;
  [[nodiscard]] Expected<bool> boolean() const;
  [[nodiscard]] Expected<std::string> string() const;
  [[nodiscard]] Expected<std::vector<double>> numbers() const;              // array of numbers
  [[nodiscard]] Expected<std::vector<std::vector<double>>> matrix() const;  // rows of equal length

  // Shorthands: the value at a relative path.
  [[nodiscard]] Expected<double> number(std::string_view path) const;
  [[nodiscard]] Expected<std::int64_t> integer(std::string_view path) const;
  [[nodiscard]] Expected<bool> boolean(std::string_view path) const;
  [[nodiscard]] Expected<std::string> string(std::string_view path) const;

  // Optional keys: the fallback when the path (or a section on it) is absent; an error when it
  // is present with the wrong type, or when a step of the path is not an object (so a wrong
  // value never silently becomes the default).
  [[nodiscard]] Expected<double> numberOr(std::string_view path, double fallback) const;
  [[nodiscard]] Expected<std::int64_t> integerOr(std::string_view path,
                                                 std::int64_t fallback) const;
  [[nodiscard]] Expected<bool> booleanOr(std::string_view path, bool fallback) const;
  [[nodiscard]] Expected<std::string> stringOr(std::string_view path, std::string fallback) const;

  // Keys of an object member that are not in `known` (typo detection); empty for non-objects.
  std::vector<std::string> unknownKeys(const std::vector<std::string_view>& known) const;

  // An Error naming this node's path, for checks the caller makes ("must be positive").
  Error error(std::string what) const;

 private:
  const Value* value_;
  std::string path_;
};

}  // namespace motorlab::json
