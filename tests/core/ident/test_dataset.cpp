// Dataset and CSV: round trip, the EMPS header, and every bad-input case with its message.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "core/ident/dataset.hpp"
#include "core/ident/subspace.hpp"

namespace motorlab::ident {
namespace {

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

const char* kGood =
    "# motorlab dataset\n"
    "# Ts: 0.02\n"
    "# source: simulated device\n"
    "# seed: 42\n"
    "# units: s, %, m, m/s\n"
    "# roles: time, input, output, output\n"
    "time,duty,position,speed\n"
    "0,10,0,0\n"
    "0.02,10,0.001,0.05\n"
    "0.04,-5,0.003,0.08\n"
    "0.06,-5,0.004,0.02\n";

TEST(IdentDataset, ParsesHeaderBlockUnitsRolesAndMetadata) {
  Expected<Dataset> d = parseCsv(kGood);
  ASSERT_TRUE(d.ok()) << d.error().message;
  EXPECT_EQ(d->size(), 4);
  EXPECT_DOUBLE_EQ(d->ts, 0.02);
  ASSERT_EQ(d->nu(), 1);
  ASSERT_EQ(d->ny(), 2);
  EXPECT_EQ(d->inputs[0].name, "duty");
  EXPECT_EQ(d->inputs[0].unit, "%");
  EXPECT_EQ(d->outputs[1].name, "speed");
  EXPECT_EQ(d->outputs[1].unit, "m/s");
  EXPECT_DOUBLE_EQ(d->y(0, 2), 0.003);
  EXPECT_DOUBLE_EQ(d->u(0, 2), -5);
  ASSERT_NE(d->meta("source"), nullptr);
  EXPECT_EQ(*d->meta("source"), "simulated device");
  EXPECT_EQ(*d->meta("seed"), "42");
}

TEST(IdentDataset, RoundTripsExactlyThroughAFile) {
  Expected<Dataset> d = parseCsv(kGood);
  ASSERT_TRUE(d.ok());
  d->y(1, 1) = 0.1 + 0.2;  // not representable in short decimal form
  d->setMeta("firmware", "0.1.0 abc123");
  const std::string path = ::testing::TempDir() + "ident_roundtrip.csv";
  ASSERT_EQ(writeCsv(d.value(), path).code, ErrorCode::kOk);
  Expected<Dataset> back = readCsv(path);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->u, d->u);
  EXPECT_EQ(back->y, d->y);
  EXPECT_EQ(back->time, d->time);
  EXPECT_EQ(back->outputs[1].unit, "m/s");
  EXPECT_EQ(*back->meta("firmware"), "0.1.0 abc123");
  std::remove(path.c_str());
}

TEST(IdentDataset, ExplicitColumnsWithoutRoles) {
  const std::string text =
      "time_s,force_in_N,position_m,reference_m\n0,1,2,3\n0.001,1.5,2.5,3\n0.002,1,2,3\n";
  CsvOptions o;
  o.time_column = "time_s";
  o.input_columns = {"force_in_N"};
  o.output_columns = {"position_m"};
  Expected<Dataset> d = parseCsv(text, o);
  ASSERT_TRUE(d.ok()) << d.error().message;
  EXPECT_NEAR(d->ts, 0.001, 1e-15);
  EXPECT_EQ(d->y(0, 1), 2.5);
}

struct BadCase {
  const char* what;
  std::string text;
  CsvOptions options;
  ErrorCode code;
  std::vector<std::string> parts;  // the message must name all of these
};

TEST(IdentDataset, EveryBadInputNamesItsLineAndColumn) {
  const std::string head = "# roles: time, input, output\ntime,u,y\n";
  CsvOptions missing;
  missing.time_column = "time";
  missing.input_columns = {"u"};
  missing.output_columns = {"speed"};
  const std::vector<BadCase> cases = {
      {"non-numeric",
       head + "0,1,2\n0.1,abc,2\n",
       {},
       ErrorCode::kParse,
       {"line 4", "column 2", "'u'", "'abc' is not a number"}},
      {"empty cell",
       head + "0,1,2\n0.1,,2\n",
       {},
       ErrorCode::kParse,
       {"line 4", "column 2", "not a number"}},
      {"NaN",
       head + "0,1,2\n0.1,1,nan\n",
       {},
       ErrorCode::kNotFinite,
       {"line 4", "column 3", "'y'", "NaN or inf"}},
      {"inf",
       head + "0,1,2\n0.1,inf,2\n",
       {},
       ErrorCode::kNotFinite,
       {"line 4", "column 2", "NaN or inf"}},
      {"columns",
       head + "0,1,2\n0.1,1\n",
       {},
       ErrorCode::kParse,
       {"line 4", "expected 3 columns, found 2"}},
      {"non-increasing",
       head + "0,1,2\n0.1,1,2\n0.1,1,2\n",
       {},
       ErrorCode::kInvalidArgument,
       {"line 5", "column 1", "non-increasing time"}},
      {"non-uniform",
       head + "0,1,2\n0.1,1,2\n0.2,1,2\n0.35,1,2\n0.4,1,2\n",
       {},
       ErrorCode::kInvalidArgument,
       {"line 6", "time step 0.15", "non-uniform"}},
      {"missing column",
       "time,u,y\n0,1,2\n0.1,1,2\n",
       missing,
       ErrorCode::kInvalidArgument,
       {"missing column", "'speed'", "time, u, y"}},
      {"too few rows", head + "0,1,2\n", {}, ErrorCode::kInvalidArgument, {"too few samples"}},
      {"no header", "# just a comment\n", {}, ErrorCode::kParse, {"no column-name row"}},
      {"bad Ts",
       "# Ts: fast\n" + head + "0,1,2\n0.1,1,2\n",
       {},
       ErrorCode::kParse,
       {"line 1", "Ts 'fast'"}},
      {"bad role",
       "# roles: time, input, sensor\ntime,u,y\n0,1,2\n0.1,1,2\n",
       {},
       ErrorCode::kParse,
       {"unknown role 'sensor'"}},
      {"units count",
       "# units: s, m\n" + head + "0,1,2\n0.1,1,2\n",
       {},
       ErrorCode::kParse,
       {"2 units for 3 columns"}},
  };
  for (const BadCase& c : cases) {
    Expected<Dataset> d = parseCsv(c.text, c.options);
    ASSERT_FALSE(d.ok()) << c.what;
    EXPECT_EQ(d.error().code, c.code) << c.what << ": " << d.error().message;
    for (const auto& part : c.parts)
      EXPECT_TRUE(contains(d.error().message, part)) << c.what << ": " << d.error().message;
  }
  Expected<Dataset> io = readCsv("/nonexistent/dir/file.csv");
  ASSERT_FALSE(io.ok());
  EXPECT_EQ(io.error().code, ErrorCode::kIo);
  EXPECT_TRUE(contains(io.error().message, "/nonexistent/dir/file.csv"));
}

TEST(IdentDataset, TooFewSamplesForOrderAndHorizon) {
  std::string text = "# roles: time, input, output\ntime,u,y\n";
  for (int k = 0; k < 60; ++k)
    text +=
        std::to_string(k * 0.1) + "," + std::to_string(k % 3) + "," + std::to_string(k % 5) + "\n";
  Expected<Dataset> d = parseCsv(text);
  ASSERT_TRUE(d.ok()) << d.error().message;
  const Error e = checkSamplesFor(d.value(), 4, 15);
  EXPECT_EQ(e.code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(
      contains(e.message, "too few samples: N = 60, order 4 with horizon 15 needs at least 93"))
      << e.message;
  EXPECT_EQ(checkSamplesFor(d.value(), 2, 5).code, ErrorCode::kOk);
  SubspaceOptions so;
  so.order = 4;
  Expected<SubspaceResult> s = subspaceIdentify(d.value(), so);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(contains(s.error().message, "too few samples: N = 60")) << s.error().message;
}

}  // namespace
}  // namespace motorlab::ident
