// Host-only: strict reading of MotorLab's JSON files on top of nlohmann-json, for the one reader
// of each format (model, controller, plant preset, session, metrics). No exceptions escape.
//
//   auto doc = json_file::parse(text);            // a syntax error names its line and column
//   json_file::Problem problem;
//   const json_file::Node root(doc.value(), problem);
//   const double ts = root.get("Ts_s").number(json_file::Range::above(0));
//   const auto np = root.get("Np").integer(1, 60);
//   if (!problem.ok()) return error(path + ": " + problem.message);
//
// A Node reports the first problem into its Problem and returns empty values after that, so a
// reader checks once at the end. Messages name the key path and what is allowed:
// "continuous.B: missing", "Np: 300 is out of range, allowed an integer in [1, 60]",
// "Ts_s: expected a number, got a string", "plant.tauc: unknown key (known: R, L, ...)".
// Strict: a missing key, a wrong type, an out-of-range value and (in parse) a duplicate key are
// problems; nothing is narrowed or dropped silently.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "core/common/expected.hpp"

namespace motorlab::json_file {

// Objects keep their key order, so files read the way they were written ("format" first).
using Json = nlohmann::ordered_json;

// RFC 8259 text to a document; no duplicate keys, nothing after the value.
Expected<Json> parse(const std::string& text);
// The file's text, parsed; errors do not repeat the path (the caller's message names it once).
Expected<Json> readFile(const std::string& path);
// The document, indented, to the file (through a temporary file, so a failed write leaves the
// old file whole). Non-finite numbers are refused, naming their key. Messages do not repeat
// the path.
Error writeFile(const std::string& path, const Json& doc);
// The indented text of a document (what writeFile writes).
std::string dump(const Json& doc);

// An interval of allowed numbers, for the checks and the messages.
struct Range {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool minOpen = false;

  static Range any() { return {}; }
  static Range above(double lo) { return {lo, std::numeric_limits<double>::infinity(), true}; }
  static Range atLeast(double lo) { return {lo, std::numeric_limits<double>::infinity(), false}; }
  static Range atMost(double hi) { return {-std::numeric_limits<double>::infinity(), hi, false}; }
  static Range between(double lo, double hi) { return {lo, hi, false}; }
  bool contains(double v) const { return (minOpen ? v > min : v >= min) && v <= max; }
  std::string text() const;  // "in [1, 60]", "> 0", ">= 0", "any"
};

struct Problem {
  std::string message;  // the first problem, "key.path: what"; empty while there is none
  bool ok() const { return message.empty(); }
};

class Node {
 public:
  Node(const Json& value, Problem& problem, std::string path = {})
      : value_(&value), problem_(&problem), path_(std::move(path)) {}

  const std::string& path() const { return path_; }
  bool absent() const { return value_ == nullptr; }
  bool has(std::string_view key) const;
  const Json* json() const { return value_; }

  // A required member (its absence is the problem "KEY: missing") or an optional one (absent()
  // when missing; reading an absent node gives the fallback without a problem).
  Node get(std::string_view key) const;
  Node find(std::string_view key) const;
  // Array access; size() is 0 for anything but an array (and reports the problem).
  std::size_t size() const;
  Node at(std::size_t index) const;

  double number(const Range& range = {}, double fallback = 0.0) const;
  std::int64_t integer(std::int64_t min, std::int64_t max, std::int64_t fallback = 0) const;
  std::string string(const std::string& fallback = {}) const;
  std::string choice(std::initializer_list<std::string_view> allowed,
                     const std::string& fallback = {}) const;
  bool boolean(bool fallback = false) const;
  std::vector<double> numbers(const Range& range = {}) const;
  // Rows of equal length; `cols` < 0: any (an empty matrix is []).
  std::vector<std::vector<double>> matrix(int rows = -1, int cols = -1) const;

  // The member names of this object, in file order.
  std::vector<std::string> keys() const;
  // Every member of this object must be one of `keys`.
  void onlyKeys(const std::vector<std::string_view>& keys) const;
  std::vector<std::string> unknownKeys(const std::vector<std::string_view>& keys) const;
  // Reports a problem at this node: "PATH: what".
  void fail(const std::string& what) const;

 private:
  Node(const Json* value, Problem& problem, std::string path)
      : value_(value), problem_(&problem), path_(std::move(path)) {}
  bool expect(bool typeOk, const char* expected) const;
  std::string child(std::string_view key) const;

  const Json* value_;
  Problem* problem_;
  std::string path_;
};

// "format" must equal `format` and "version" be an integer in [1, newest]; returns the version
// (0 after a problem). A newer version is refused with both numbers in the message.
int formatVersion(const Node& root, std::string_view format, int newest);

// The name of a value's type for messages: "a string", "an object", "null".
std::string typeName(const Json& value);

}  // namespace motorlab::json_file
