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

// What spreadsheets and loggers write: semicolons or tabs, quoted names, a time column in ms,
// us, ns or minutes, timestamps with jitter. Each is read as the same data, and the reader says
// what it assumed.
TEST(IdentDataset, ReadsOtherDelimitersTimeUnitsAndJitteredStamps) {
  const std::string rows[] = {"0", "0.5", "1.5", "1.0", "2.5", "1.0", "-1", "2.0"};
  const auto table = [&](const std::string& head, char sep, double timeScale,
                         const double* jitter) {
    std::string text = head;
    for (int k = 0; k < 4; ++k) {
      const double t = (0.01 * k + (jitter ? jitter[k] : 0.0)) * timeScale;
      char cell[32];
      std::snprintf(cell, sizeof(cell), "%.9g", t);
      text += std::string(cell) + sep + rows[2 * k] + sep + rows[2 * k + 1] + "\n";
    }
    return text;
  };
  const auto expectSame = [](const Expected<Dataset>& d, const char* what) {
    ASSERT_TRUE(d.ok()) << what << ": " << d.error().message;
    EXPECT_EQ(d->size(), 4) << what;
    EXPECT_NEAR(d->ts, 0.01, 1e-12) << what;
    ASSERT_EQ(d->nu(), 1) << what;
    EXPECT_EQ(d->inputs[0].name, "u") << what;
    EXPECT_EQ(d->outputs[0].name, "y") << what;
    EXPECT_DOUBLE_EQ(d->u(0, 3), -1.0) << what;
    EXPECT_DOUBLE_EQ(d->y(0, 2), 1.0) << what;
  };
  Expected<Dataset> d = parseCsv(table("time;u;y\n", ';', 1, nullptr));
  expectSame(d, "semicolons");
  EXPECT_TRUE(d->reading_notes.empty());
  expectSame(parseCsv(table("time\tu\ty\n", '\t', 1, nullptr)), "tabs");
  expectSame(parseCsv(table("\"time\",\"u\",\"y\"\n", ',', 1, nullptr)), "quoted names");
  d = parseCsv(table("\xEF\xBB\xBFtime,u,y\n", ',', 1, nullptr));
  expectSame(d, "a byte order mark");
  Expected<CsvTable> head = parseCsvTable("\xEF\xBB\xBFtime,u,y\n");
  ASSERT_TRUE(head.ok());
  EXPECT_EQ(head->columns[0], "time");

  d = parseCsv(table("t_ms,u,y\n", ',', 1e3, nullptr));
  expectSame(d, "ms by name");
  ASSERT_EQ(d->reading_notes.size(), 1u);
  EXPECT_EQ(d->reading_notes[0], "time 't_ms' read in ms (its name)");
  EXPECT_NEAR(d->time[3], 0.03, 1e-12);
  d = parseCsv(table("time [us],u,y\n", ',', 1e6, nullptr));
  expectSame(d, "us by name");
  d = parseCsv("# units: ms, %, m\n" + table("stamp,u,y\n", ',', 1e3, nullptr));
  expectSame(d, "ms by unit");
  ASSERT_EQ(d->reading_notes.size(), 1u);
  EXPECT_EQ(d->reading_notes[0], "time 'stamp' read in ms (its unit)");
  expectSame(parseCsv("# units: s, %, m\n" + table("t_ms,u,y\n", ',', 1, nullptr)),
             "the unit wins over the name");
  d = parseCsv(table("t_ns,u,y\n", ',', 1e9, nullptr));
  expectSame(d, "ns by name");
  ASSERT_EQ(d->reading_notes.size(), 1u);
  EXPECT_EQ(d->reading_notes[0], "time 't_ns' read in ns (its name)");
  // A slow process logged in minutes: 0.01 s is 1/6000 min.
  d = parseCsv("# units: min, %, m\n" + table("t,u,y\n", ',', 1.0 / 60.0, nullptr));
  expectSame(d, "minutes by unit");
  EXPECT_EQ(d->reading_notes[0], "time 't' read in min (its unit)");
  // A unit that is not one of time: refused by name, not read as seconds.
  d = parseCsv("# units: furlong, %, m\n" + table("t,u,y\n", ',', 1, nullptr));
  ASSERT_FALSE(d.ok());
  EXPECT_EQ(d.error().message,
            "time column 't': its unit 'furlong' is not a time unit (s, ms, us, ns, min or h)");

  // Stamps off the grid (a logger's clock): uniform, Ts the least-squares slope of the stamps,
  // the deviation from the grid through their mean noted. t = 0, 0.012, 0.018, 0.030: slope
  // sum (k - 1.5) t_k / sum (k - 1.5)^2 = 0.048 / 5 = 0.0096; t_k - k Ts = 0, 0.0024, -0.0012,
  // 0.0012, mean 0.0006; the largest deviation 0.0018 = 18.75 % of Ts.
  const double jitter[] = {0.0, 0.002, -0.002, 0.0};
  d = parseCsv(table("time,u,y\n", ',', 1, jitter));
  ASSERT_TRUE(d.ok()) << d.error().message;
  EXPECT_NEAR(d->ts, 0.0096, 1e-12);
  ASSERT_EQ(d->reading_notes.size(), 1u);
  EXPECT_TRUE(contains(d->reading_notes[0], "timestamps jitter by up to 18.8 % of Ts"))
      << d->reading_notes[0];
  // A missing sample is not jitter: refused as before.
  const double gap[] = {0.0, 0.0, 0.0, 0.01};
  d = parseCsv(table("time,u,y\n", ',', 1, gap));
  ASSERT_FALSE(d.ok());
  EXPECT_TRUE(contains(d.error().message, "non-uniform sampling")) << d.error().message;
  // A decimal comma behind semicolons is named.
  d = parseCsv("time;u;y\n0;1,5;2\n0.01;1;2\n");
  ASSERT_FALSE(d.ok());
  EXPECT_TRUE(contains(d.error().message, "'1,5' is not a number (a decimal comma?"))
      << d.error().message;
}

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
  // A binary "cell" is quoted short and printable.
  std::string junk = head + "0,1,2\n0.1,";
  for (int b = 0; b < 3000; ++b) junk += static_cast<char>(b % 3 == 0 ? 1 + b % 8 : 128 + b % 128);
  Expected<Dataset> binary = parseCsv(junk + ",2\n");
  ASSERT_FALSE(binary.ok());
  EXPECT_LT(binary.error().message.size(), 120u) << binary.error().message;
  EXPECT_TRUE(contains(binary.error().message, "...' is not a number")) << binary.error().message;
  for (char c : binary.error().message) EXPECT_TRUE(c >= 0x20 && c < 0x7f);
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
