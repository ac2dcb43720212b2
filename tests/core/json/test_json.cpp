#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <string>

#include "core/common/json/json.hpp"

namespace json = motorlab::json;

namespace {

json::Value mustParse(std::string_view text) {
  auto r = json::parse(text);
  EXPECT_TRUE(r.ok()) << r.error().toString() << " in: " << text;
  return r.ok() ? r.value() : json::Value();
}

json::Error mustFail(std::string_view text) {
  auto r = json::parse(text);
  EXPECT_FALSE(r.ok()) << "accepted: " << text;
  return r.error();
}

std::string mustWrite(const json::Value& v, int indent = 2) {
  auto r = json::write(v, json::WriteOptions{indent});
  EXPECT_TRUE(r.ok()) << r.error().toString();
  return r.ok() ? r.value() : std::string();
}

}  // namespace

TEST(JsonParse, Scalars) {
  EXPECT_TRUE(mustParse("null").isNull());
  EXPECT_TRUE(mustParse(" true ").asBool());
  EXPECT_FALSE(mustParse("false").asBool());
  EXPECT_EQ(mustParse("-12.5e-1").asNumber(), -1.25);
  EXPECT_EQ(mustParse("0").asNumber(), 0.0);
  EXPECT_EQ(mustParse("1E3").asNumber(), 1000.0);
  EXPECT_EQ(mustParse("\"a\\n\\\"b\\\\/\\/\"").asString(), "a\n\"b\\//");
  EXPECT_TRUE(std::signbit(mustParse("-0").asNumber()));
}

TEST(JsonParse, ObjectKeepsKeyOrder) {
  const json::Value v = mustParse(R"({"z": 1, "a": [true, null], "m": {"x": "y"}})");
  ASSERT_TRUE(v.isObject());
  ASSERT_EQ(v.size(), 3u);
  EXPECT_EQ(v.asObject()[0].key, "z");
  EXPECT_EQ(v.asObject()[1].key, "a");
  EXPECT_EQ(v.asObject()[2].key, "m");
  EXPECT_EQ(v.find("a")->asArray().size(), 2u);
  EXPECT_EQ(v.find("m")->find("x")->asString(), "y");
  EXPECT_EQ(v.find("nope"), nullptr);
}

TEST(JsonParse, UnicodeEscapesAndUtf8) {
  // U+00E9 (2 bytes), U+20AC (3 bytes), U+1F600 via a surrogate pair (4 bytes).
  EXPECT_EQ(mustParse(R"("\u00e9\u20AC\ud83d\ude00")").asString(),
            "\xC3\xA9\xE2\x82\xAC\xF0\x9F\x98\x80");
  EXPECT_EQ(mustParse("\"\xCE\xA9 ok\"").asString(), "\xCE\xA9 ok");  // raw UTF-8 passes
  EXPECT_EQ(mustParse(R"("\u0000")").asString(), std::string(1, '\0'));
}

TEST(JsonParse, ErrorsNameLineColumnAndExpectation) {
  json::Error e = mustFail("{\n  \"a\": 1,\n  \"b\" 2\n}");
  EXPECT_EQ(e.line, 3);
  EXPECT_EQ(e.column, 7);
  EXPECT_EQ(e.what, "expected ':' after an object key");
  EXPECT_EQ(e.toString(), "3:7: expected ':' after an object key");

  e = mustFail("[1, 2,]");
  EXPECT_EQ(e.line, 1);
  EXPECT_EQ(e.column, 7);
  EXPECT_NE(e.what.find("trailing comma"), std::string::npos);

  e = mustFail("{\"a\": 1,}");
  EXPECT_EQ(e.column, 9);
  EXPECT_NE(e.what.find("trailing comma"), std::string::npos);

  // Columns count characters, not bytes: the two-byte Omega is one column.
  e = mustFail("[\"\xCE\xA9\", x]");
  EXPECT_EQ(e.column, 7);
  EXPECT_NE(e.what.find("expected a value"), std::string::npos);
}

TEST(JsonParse, RejectsWhatStrictJsonForbids) {
  const char* bad[] = {
      "",
      "   ",
      "01",
      "1.",
      ".5",
      "-",
      "1e",
      "+1",
      "NaN",
      "Infinity",
      "[1 2]",
      "{\"a\" 1}",
      "{a: 1}",
      "[1,]",
      "{\"a\":1,}",
      "// c\n1",
      "1 2",
      "\"abc",
      "\"\t\"",
      "\"\\x\"",
      "\"\\u12\"",
      "\"\\ud800\"",
      "\"\\udc00\"",
      "\"\xC3\"",
      "\"\xC0\xAF\"",
      "\"\xED\xA0\x80\"",
      "\"\xF5\x80\x80\x80\"",
      "tru",
      "nul",
      "[",
      "{\"a\":1,\"a\":2}",
      "1e999",
      "-1e400",
  };
  for (const char* text : bad) {
    auto r = json::parse(text);
    EXPECT_FALSE(r.ok()) << "accepted: " << text;
    if (!r.ok()) {
      EXPECT_GE(r.error().line, 1) << text;
      EXPECT_GE(r.error().column, 1) << text;
      EXPECT_FALSE(r.error().what.empty()) << text;
    }
  }
  EXPECT_EQ(mustFail("{\"a\":1,\"a\":2}").what, "duplicate key \"a\"");
  EXPECT_EQ(mustFail("1e999").what, "number out of range for a double");
}

TEST(JsonParse, UnderflowIsZeroNotAnError) {
  EXPECT_EQ(mustParse("1e-400").asNumber(), 0.0);
  EXPECT_TRUE(std::signbit(mustParse("-0.0001e-400").asNumber()));
  EXPECT_EQ(mustParse("4.9406564584124654e-324").asNumber(),
            std::numeric_limits<double>::denorm_min());
}

TEST(JsonParse, DepthIsBounded) {
  std::string deep(json::kMaxDepth, '[');
  deep += std::string(json::kMaxDepth, ']');
  EXPECT_TRUE(json::parse(deep).ok());
  std::string tooDeep(json::kMaxDepth + 1, '[');
  tooDeep += std::string(json::kMaxDepth + 1, ']');
  const json::Error e = mustFail(tooDeep);
  EXPECT_NE(e.what.find("nesting deeper"), std::string::npos);
  // 100000 brackets must fail cleanly, not overflow the stack.
  EXPECT_FALSE(json::parse(std::string(100000, '[')).ok());
}

TEST(JsonWrite, StablePrettyPrinting) {
  json::Value v = json::Value::object();
  v.set("name", "default");
  v.set("R", 0.6);
  json::Value rows = json::Value::array();
  rows.push(json::Value::numbers({1.0, 0.02}));
  rows.push(json::Value::numbers({0.0, 1.0}));
  v.set("A", rows);
  v.set("empty", json::Value::object());
  v.set("flags", json::Value(json::Value::Array{true, nullptr}));
  v.set("R", 0.5);  // replaces in place, keeps the position
  EXPECT_EQ(mustWrite(v),
            "{\n"
            "  \"name\": \"default\",\n"
            "  \"R\": 0.5,\n"
            "  \"A\": [\n"
            "    [1, 0.02],\n"
            "    [0, 1]\n"
            "  ],\n"
            "  \"empty\": {},\n"
            "  \"flags\": [true, null]\n"
            "}\n");
  EXPECT_EQ(mustWrite(v, -1),
            R"({"name":"default","R":0.5,"A":[[1,0.02],[0,1]],"empty":{},"flags":[true,null]})");
}

TEST(JsonValue, ArithmeticTypesBecomeNumbers) {
  const std::size_t n = 3;
  const float f = 0.5f;
  json::Value v = json::Value::object();
  v.set("n", n);
  v.set("f", f);
  v.set("i", -7);
  v.set("b", true);
  v.set("s", "text");
  EXPECT_EQ(v.find("n")->asNumber(), 3.0);
  EXPECT_EQ(v.find("f")->asNumber(), 0.5);
  EXPECT_EQ(v.find("i")->asNumber(), -7.0);
  EXPECT_TRUE(v.find("b")->isBool());
  EXPECT_TRUE(v.find("s")->isString());
  EXPECT_EQ(mustWrite(v, -1), R"({"n":3,"f":0.5,"i":-7,"b":true,"s":"text"})");
  // Wrong-type accessors give neutral values, never undefined behaviour.
  EXPECT_EQ(v.find("s")->asNumber(), 0.0);
  EXPECT_TRUE(v.find("n")->asString().empty());
  EXPECT_EQ(v.find("n")->size(), 0u);
}

TEST(JsonWrite, EscapesStrings) {
  const json::Value v(std::string("q\"b\\n\n\x01\xC3\xA9"));
  EXPECT_EQ(mustWrite(v, -1), "\"q\\\"b\\\\n\\n\\u0001\xC3\xA9\"");
  EXPECT_EQ(mustParse(mustWrite(v)).asString(), v.asString());
}

TEST(JsonWrite, DoublesRoundTripExactly) {
  EXPECT_EQ(json::formatNumber(0.1), "0.1");
  EXPECT_EQ(json::formatNumber(1e21), "1e+21");
  EXPECT_EQ(json::formatNumber(-0.0), "-0");
  EXPECT_EQ(json::formatNumber(0.504), "0.504");
  std::mt19937_64 gen(12345);
  std::uniform_int_distribution<std::uint64_t> bits;
  int tested = 0;
  while (tested < 20000) {
    const std::uint64_t b = bits(gen);
    double x = 0.0;
    std::memcpy(&x, &b, sizeof x);
    if (!std::isfinite(x)) continue;
    ++tested;
    const double back = mustParse(json::formatNumber(x)).asNumber();
    ASSERT_EQ(std::memcmp(&x, &back, sizeof x), 0) << json::formatNumber(x);
  }
  const double edge[] = {std::numeric_limits<double>::max(),
                         std::numeric_limits<double>::min(),
                         std::numeric_limits<double>::denorm_min(),
                         2.0 / 3.0,
                         1e-300,
                         123456789012345678.0};
  for (double x : edge) EXPECT_EQ(mustParse(json::formatNumber(x)).asNumber(), x);
}

TEST(JsonWrite, NonFiniteIsAnErrorNamingThePath) {
  json::Value v = json::Value::object();
  json::Value a = json::Value::array();
  a.push(1.0);
  a.push(std::nan(""));
  v.set("model", json::Value::object()).set("B", a);
  auto r = json::write(v);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().toString(), "model.B[1]: non-finite number cannot be written as JSON");
}

TEST(JsonWrite, ParseWriteParseIsIdentity) {
  const char* text = R"({"a":[1,2.5,-3e-7,{"b":null}],"c":"\u00e9","d":{"e":[[]],"f":false}})";
  const json::Value v = mustParse(text);
  const std::string pretty = mustWrite(v);
  EXPECT_EQ(mustParse(pretty), v);
  EXPECT_EQ(mustWrite(mustParse(pretty)), pretty);  // stable: a second pass changes nothing
  EXPECT_EQ(mustWrite(v, -1),
            R"({"a":[1,2.5,-3e-07,{"b":null}],"c":"é","d":{"e":[[]],"f":false}})");
}

TEST(JsonNode, TypedLookupNamesThePath) {
  const json::Value doc =
      mustParse(R"({"plant": {"R": "0.6", "L": 0.0015, "n": 3, "m": [[1, 2], [3]]},
                                        "list": [1, "x"]})");
  const json::Node root(doc);
  EXPECT_EQ(root.number("plant.L").value(), 0.0015);
  EXPECT_EQ(root.integer("plant.n").value(), 3);

  auto r = root.number("plant.R");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().toString(), "plant.R: expected a number, got a string");

  r = root.number("plant.J");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().toString(), "plant.J: missing");

  r = root.number("plant.L.x");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().toString(), "plant.L: expected an object, got a number");

  auto i = root.integer("plant.L");
  ASSERT_FALSE(i.ok());
  EXPECT_EQ(i.error().toString(), "plant.L: expected an integer");

  r = root.number("list[1]");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().toString(), "list[1]: expected a number, got a string");
  EXPECT_EQ(root.number("list[0]").value(), 1.0);
  EXPECT_EQ(root.get("list[5]").error().toString(), "list[5]: missing (array has 2 elements)");

  auto m = root.get("plant.m").value().matrix();
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.error().toString(), "plant.m[1]: row has 1 columns, expected 2");

  const auto plant = root.get("plant").value();
  EXPECT_EQ(plant.error("must be positive").toString(), "plant: must be positive");
  const auto unknown = plant.unknownKeys({"R", "L", "n"});
  ASSERT_EQ(unknown.size(), 1u);
  EXPECT_EQ(unknown[0], "plant.m");
  EXPECT_TRUE(root.has("plant.m[1][0]"));
  EXPECT_FALSE(root.has("plant.m[1][1]"));
}

TEST(JsonNode, OptionalLookupsFallBackOnlyWhenAbsent) {
  const json::Value doc = mustParse(R"({"mpc": {"Np": 30, "R": 0.1, "name": "x", "on": true,
                                                "bad": "1"}})");
  const json::Node root(doc);
  EXPECT_EQ(root.numberOr("mpc.R", 7.0).value(), 0.1);
  EXPECT_EQ(root.numberOr("mpc.Q", 7.0).value(), 7.0);
  EXPECT_EQ(root.integerOr("mpc.Np", 4).value(), 30);
  EXPECT_EQ(root.integerOr("mpc.Nc", 4).value(), 4);
  EXPECT_TRUE(root.booleanOr("mpc.on", false).value());
  EXPECT_FALSE(root.booleanOr("mpc.off", false).value());
  EXPECT_EQ(root.stringOr("mpc.name", "d").value(), "x");
  EXPECT_EQ(root.stringOr("mpc.label", "d").value(), "d");
  auto bad = root.numberOr("mpc.bad", 1.0);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().toString(), "mpc.bad: expected a number, got a string");
  EXPECT_EQ(root.integerOr("mpc.R", 0).error().toString(), "mpc.R: expected an integer");
  EXPECT_EQ(root.numberOr("plant.R", 0.6).value(), 0.6);  // a whole optional section absent
  EXPECT_EQ(root.numberOr("mpc.Np.x", 1.0).error().toString(),
            "mpc.Np: expected an object, got a number");  // a wrong shape is not "absent"
}

TEST(JsonFile, WriteThenReadAndNamedFileErrors) {
  const std::string path = ::testing::TempDir() + "motorlab_json_test.json";
  json::Value v = json::Value::object();
  v.set("Ts", 0.02);
  ASSERT_TRUE(json::writeFile(path, v).ok());
  auto back = json::parseFile(path);
  ASSERT_TRUE(back.ok()) << back.error().toString();
  EXPECT_EQ(back.value(), v);

  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    std::fputs("{\"Ts\": }", f);
    std::fclose(f);
  }
  auto bad = json::parseFile(path);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().toString(), path +
                                        ":1:8: expected a value (null, true, false, number, "
                                        "string, array or object)");
  std::remove(path.c_str());
  auto missing = json::parseFile(path);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().toString(), path + ": cannot open file for reading");
}

TEST(JsonParse, RandomBytesNeverCrash) {
  std::mt19937 gen(7);
  const std::string alphabet = "{}[],:\"\\ u0123456789.eE+-truefalsnl\n\x80\xC3\xA9";
  int accepted = 0;
  for (int n = 0; n < 20000; ++n) {
    std::string s(gen() % 24, ' ');
    for (char& c : s) c = alphabet[gen() % alphabet.size()];
    auto r = json::parse(s);
    if (r.ok()) {
      ++accepted;
      EXPECT_EQ(mustParse(mustWrite(r.value())), r.value());
    } else {
      EXPECT_GE(r.error().line, 1);
    }
  }
  EXPECT_GT(accepted, 0);  // some random texts are valid documents (numbers, strings)
}
