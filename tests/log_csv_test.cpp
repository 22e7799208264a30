// Motion-log CSV reader: the simulator's layout, real-world column mappings and units, and one
// clear error (file, line, column, value, rule) for every class of bad log.

#include "io/log_csv.h"
#include "core/input_error.h"
#include "io/csv_table.h"
#include "io/text_file.h"
#include "io/user_path_csv.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

namespace feedtune {
namespace {

// Tiny logs keep these tests fast; the minimum length has its own test.
LogFormat small_format() {
  LogFormat f;
  f.minimum_samples = 3;
  return f;
}

constexpr const char* kSimulatorHeader =
    "t,ref_x,pos_x,vel_x,force_x,command_x,ref_y,pos_y,vel_y,force_y,command_y,contour_error\n";

/// n rows in the simulator's layout at 20 kHz: pos = k um, force = k N on x (2k on y).
std::string simulator_log(int n) {
  std::string s = kSimulatorHeader;
  for (int k = 0; k < n; ++k) {
    s += fmt::format("{:.9g},0,{},0.5,{},{},0,{},0.25,{},{},0\n", k * 5e-5, k * 1e-6, k, k,
                     2e-6 * k, 2 * k, 2 * k);
  }
  return s;
}

/// Expects parse_motion_log to throw an InputError whose field contains `field` and whose
/// message contains `rule`.
void expect_error(const std::string& text, const LogFormat& format, const std::string& field,
                  const std::string& rule) {
  try {
    parse_motion_log(text, "log.csv", format);
    ADD_FAILURE() << "no error; expected " << field << ": " << rule;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "log.csv");
    EXPECT_NE(e.field().find(field), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(rule), std::string::npos) << e.what();
  }
}

TEST(LogCsvTest, ReadsTheSimulatorLayout) {
  const MotionLog log = parse_motion_log(simulator_log(10), "log.csv", small_format());
  ASSERT_EQ(log.axes.size(), 2u);
  EXPECT_EQ(log.axes[0].axis, "x");
  EXPECT_EQ(log.axes[1].axis, "y");
  EXPECT_EQ(log.samples(), 10);
  EXPECT_NEAR(log.sample_time_s, 5e-5, 1e-12);
  EXPECT_DOUBLE_EQ(log.axes[1].position_m[3], 6e-6);
  EXPECT_DOUBLE_EQ(log.axes[0].force_n[7], 7.0);
  // vel_* is the simulator's true velocity: never read unless mapped, and the user is told.
  EXPECT_TRUE(log.axes[0].velocity_m_per_s.empty());
  ASSERT_EQ(log.notes.size(), 2u);
  EXPECT_NE(log.notes[0].find("vel_x not used"), std::string::npos);
}

// A log read from a file, and from a pipe (no size to read it in one go: `<(zcat log.gz)`), is
// the log parsed from its text.
TEST(LogCsvTest, ReadsAFileAndAPipe) {
  const std::string text = simulator_log(300);
  const std::string dir = testing::TempDir();
  const std::string file = dir + "/feedtune_log_csv_file.csv",
                    fifo = dir + "/feedtune_log_csv_fifo.csv";
  {
    std::ofstream out(file, std::ios::binary);
    out << text;
  }
  const MotionLog parsed = parse_motion_log(text, file, small_format());
  EXPECT_EQ(read_motion_log(file, small_format()).axes[1].position_m, parsed.axes[1].position_m);
  std::remove(fifo.c_str());
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  std::thread writer([&] {
    std::ofstream out(fifo, std::ios::binary);
    out << text;
  });
  const MotionLog piped = read_motion_log(fifo, small_format());
  writer.join();
  EXPECT_EQ(piped.axes[1].position_m, parsed.axes[1].position_m);
  EXPECT_EQ(piped.time_s, parsed.time_s);
  std::remove(fifo.c_str());
  std::remove(file.c_str());
}

TEST(LogCsvTest, MapsColumnsAndConvertsUnits) {
  // A machine log: time in ms, encoder counts of 0.1 um, motor current, a measured velocity.
  std::string text = "# exported by the drive\ntime_ms, enc, iq, speed\n";
  for (int k = 0; k < 6; ++k)
    text += fmt::format("{}, {}, {}, {}\r\n", 0.1 * k, 10 * k, 0.5 * k, 1000 * k);
  text += "\n# end\n";
  LogFormat f = small_format();
  f.time_column = "time_ms";
  f.seconds_per_time_unit = 1e-3;
  f.position_unit = PositionUnit::kCounts;
  f.encoder_resolution_m = 1e-7;
  f.axes = {AxisColumns{"x", "enc", "", "iq", 124.76, "speed"}};
  const MotionLog log = parse_motion_log(text, "m.csv", f);
  ASSERT_EQ(log.samples(), 6);
  EXPECT_NEAR(log.sample_time_s, 1e-4, 1e-15);
  EXPECT_NEAR(log.axes[0].position_m[5], 50 * 1e-7, 1e-18);
  EXPECT_NEAR(log.axes[0].force_n[2], 1.0 * 124.76, 1e-12);
  EXPECT_NEAR(log.axes[0].velocity_m_per_s[3], 3000 * 1e-7, 1e-15);
  EXPECT_DOUBLE_EQ(log.axes[0].force_constant_n_per_a, 124.76);

  f.position_unit = PositionUnit::kMillimeter;
  EXPECT_NEAR(parse_motion_log(text, "m.csv", f).axes[0].position_m[1], 10e-3, 1e-15);
  f.position_unit = PositionUnit::kMicrometer;
  EXPECT_NEAR(parse_motion_log(text, "m.csv", f).axes[0].position_m[1], 10e-6, 1e-18);
}

TEST(LogCsvTest, DropsTheShortLastIntervalOfADecimatedSimulatorLog) {
  // `simulate --log-every N` always logs the final sample, closer than N samples.
  std::string text = simulator_log(6);
  text += fmt::format("{:.9g},0,1e-5,0,1,1,0,1e-5,0,1,1,0\n", 5 * 5e-5 + 2e-5);
  const MotionLog log = parse_motion_log(text, "log.csv", small_format());
  EXPECT_EQ(log.samples(), 6);
  EXPECT_NE(log.notes.back().find("last row (line 8) dropped"), std::string::npos)
      << log.notes.back();
}

TEST(LogCsvTest, AcceptsJitterWithinTheTolerance) {
  std::string text = "t,pos_x,force_x\n";
  for (int k = 0; k < 8; ++k) text += fmt::format("{},{},0\n", k * 1e-3 + (k % 2 ? 5e-6 : 0.0), k);
  EXPECT_EQ(parse_motion_log(text, "j.csv", small_format()).samples(), 8);
}

TEST(LogCsvTest, EveryClassOfBadLogHasItsError) {
  const LogFormat f = small_format();
  const std::string good = simulator_log(8);
  const auto replace_line = [&](int line, const std::string& row) {
    std::string text;
    int n = 0;
    std::size_t start = 0;
    while (start < good.size()) {
      const std::size_t end = good.find('\n', start);
      ++n;
      text += (n == line ? row : good.substr(start, end - start)) + "\n";
      start = end + 1;
    }
    return text;
  };

  expect_error("", f, "", "no header row");
  expect_error("# only a comment\n\n", f, "", "no header row");
  expect_error("t,pos_x,pos_x,force_x\n0,0,0,0\n", f, "line 1, column pos_x", "column named twice");
  expect_error("t,,force_x\n", f, "line 1", "header field 2 is empty");
  expect_error("t,ref_x,force_x\n0,0,0\n", f, "line 1", "no pos_x or pos_y column");
  expect_error("t,pos_x\n0,0\n", f, "line 1", "no column 'force_x' (force of axis x)");
  expect_error("time,pos_x,force_x\n0,0,0\n", f, "line 1", "no column 't' (time)");
  // Columns of the wrong length: a short and a long row.
  expect_error(replace_line(4, "1e-4,0,2e-6,0.5,2,2,0,4e-6,0.25"), f, "line 4",
               "as many fields as the header (12");
  expect_error(replace_line(5, "1.5e-4,0,3e-6,0.5,3,3,0,6e-6,0.25,6,6,0,9"), f, "line 5",
               "as many fields");
  // Missing values, text, non-finite numbers.
  expect_error(replace_line(3, "5e-05,0,,0.5,1,1,0,2e-6,0.25,2,2,0"), f, "line 3, column pos_x",
               "missing value");
  expect_error(replace_line(3, "5e-05,0,1e-6,0.5,NA,1,0,2e-6,0.25,2,2,0"), f,
               "line 3, column force_x", "not a number");
  expect_error(replace_line(3, "5e-05,0,1e-6,0.5,1,1,0,nan,0.25,2,2,0"), f, "line 3, column pos_y",
               "must be finite");
  expect_error(replace_line(3, "5e-05,0,1e-6,0.5,1,1,0,2e-6,0.25,-inf,2,0"), f,
               "line 3, column force_y", "must be finite");
  expect_error(replace_line(3, "5e-05,0,1e400,0.5,1,1,0,2e-6,0.25,2,2,0"), f,
               "line 3, column pos_x", "out of range");
  expect_error(replace_line(3, "5e-05,0,1e-6,0.5,-1e999,1,0,2e-6,0.25,2,2,0"), f,
               "line 3, column force_x", "out of range");
  // Time stamps: repeated, decreasing, a gap, jitter beyond the tolerance.
  expect_error(replace_line(4, "5e-05,0,2e-6,0.5,2,2,0,4e-6,0.25,4,4,0"), f, "line 4, column t",
               "increase strictly");
  expect_error(replace_line(4, "0,0,2e-6,0.5,2,2,0,4e-6,0.25,4,4,0"), f, "line 4, column t",
               "increase strictly");
  std::string gap = kSimulatorHeader;  // sample k = 4 missing
  for (int k = 0; k < 9; ++k) {
    if (k != 4) gap += fmt::format("{:.9g},0,0,0,0,0,0,0,0,0,0,0\n", k * 5e-5);
  }
  expect_error(gap, f, "line 6, column t", "irregular sampling");
  expect_error(replace_line(4, "0.000101,0,2e-6,0.5,2,2,0,4e-6,0.25,4,4,0"), f, "line 4, column t",
               "irregular sampling");
  // A valid but too short log.
  LogFormat strict = f;
  strict.minimum_samples = 200;
  expect_error(good, strict, "", "too short: identification needs at least 200 samples");
  // A velocity column that is not there, and a column mapped twice.
  LogFormat v = f;
  v.axes = {AxisColumns{"x", "", "", "", 0.0, "speed_x"}};
  expect_error(good, v, "line 1", "no column 'speed_x' (velocity of axis x)");
  v.axes = {AxisColumns{"x", "pos_x", "pos_x", "", 0.0, ""}};
  expect_error(good, v, "line 1, column pos_x", "column mapped twice");
}

TEST(LogCsvTest, BadFormatsAreRejectedBeforeReading) {
  LogFormat f = small_format();
  f.position_unit = PositionUnit::kCounts;
  EXPECT_NE(validate(f).find("encoder resolution"), std::string::npos);
  f.position_unit = PositionUnit::kMeter;
  f.axes = {AxisColumns{"x", "", "", "iq_x", 0.0, ""}};
  EXPECT_NE(validate(f).find("force constant"), std::string::npos);
  f.axes = {AxisColumns{"x", "", "force_x", "iq_x", 1.0, ""}};
  EXPECT_NE(validate(f).find("not both"), std::string::npos);
  EXPECT_THROW(parse_motion_log(simulator_log(5), "log.csv", f), InputError);
  try {
    read_motion_log("/nonexistent/run.csv", small_format());
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "/nonexistent/run.csv");
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos);
  }
}

// ---------------------------------------------------------------------------------------
// Dialects: the one CSV reader (io/csv_table.h) that logs and user paths share.

/// `text` rewritten: every ',' becomes `delimiter`, the header names are quoted, each line ends
/// with `eol`, and `prefix` (a BOM, a "sep=" line) comes first.
std::string redialect(const std::string& text, char delimiter, const std::string& eol,
                      const std::string& prefix, bool quote_header) {
  std::string out = prefix;
  std::size_t start = 0;
  bool header = true;
  while (start < text.size()) {
    const std::size_t end = text.find('\n', start);
    std::string line = text.substr(start, end - start);
    start = end + 1;
    std::string converted;
    if (header && quote_header) {
      converted = "\"";
      for (const char ch : line)
        converted += ch == ',' ? std::string("\"") + delimiter + " \"" : std::string(1, ch);
      converted += "\"";
    } else {
      for (const char ch : line) converted += ch == ',' ? delimiter : ch;
    }
    header = false;
    out += converted + eol;
  }
  return out;
}

/// The log's columns, equal to the plain log's.
void expect_same_log(const MotionLog& got, const MotionLog& plain) {
  EXPECT_EQ(got.time_s, plain.time_s);
  ASSERT_EQ(got.axes.size(), plain.axes.size());
  for (std::size_t a = 0; a < got.axes.size(); ++a) {
    EXPECT_EQ(got.axes[a].position_m, plain.axes[a].position_m);
    EXPECT_EQ(got.axes[a].force_n, plain.axes[a].force_n);
  }
}

TEST(CsvDialectTest, EveryAcceptedDialectReadsTheSameLog) {
  const std::string text = simulator_log(12);
  const MotionLog plain = parse_motion_log(text, "log.csv", small_format());
  struct Dialect {
    const char* what;
    std::string text;
    char delimiter;  // given; 0: detected
  };
  const std::string bom = "\xEF\xBB\xBF";
  const std::vector<Dialect> dialects = {
      {"UTF-8 BOM", bom + text, 0},
      {"CRLF", redialect(text, ',', "\r\n", "", false), 0},
      {"';'", redialect(text, ';', "\n", "", false), 0},
      {"tab", redialect(text, '\t', "\n", "", false), 0},
      {"quoted header", redialect(text, ',', "\n", "", true), 0},
      {"';', BOM, quoted header, CRLF", redialect(text, ';', "\r\n", bom, true), 0},
      {"Excel's sep= line", redialect(text, ';', "\n", "sep=;\n", false), 0},
      {"given ';'", redialect(text, ';', "\n", "", false), ';'},
      {"given tab, quoted header", redialect(text, '\t', "\n", "", true), '\t'},
      {"BOM before comments", bom + "# drive export\n\n" + text, 0},
  };
  for (const Dialect& d : dialects) {
    SCOPED_TRACE(d.what);
    LogFormat f = small_format();
    f.delimiter = d.delimiter;
    expect_same_log(parse_motion_log(d.text, "log.csv", f), plain);
  }
  // RFC 4180 quoting in the rows: quoted numbers, a quoted text column holding the delimiter
  // and "" escapes, blanks around quotes.
  std::string quoted = "\"t\";\"pos_x\";\"note \"\"a;b\"\"\";force_x\n";
  for (int k = 0; k < 4; ++k) {
    quoted += fmt::format("\"{}\"; {} ;\"x;\"\"{}\"\"\" ; \"{}\"\n", k * 1e-3, k * 1e-6, k, k);
  }
  const MotionLog q = parse_motion_log(quoted, "q.csv", small_format());
  ASSERT_EQ(q.samples(), 4);
  EXPECT_DOUBLE_EQ(q.axes[0].position_m[3], 3e-6);
  EXPECT_DOUBLE_EQ(q.axes[0].force_n[2], 2.0);
  CsvReader reader(quoted, "q.csv");
  EXPECT_EQ(reader.header()[2], "note \"a;b\"");
  ASSERT_TRUE(reader.next_row());
  EXPECT_EQ(reader.field(2), "x;\"0\"");
}

/// Expects `read` to throw an InputError naming file `file`, whose field contains `field` and
/// whose message contains `rule`, at most kMessageBound characters long.
template <class Read>
void expect_refusal(Read read, const std::string& file, const std::string& field,
                    const std::string& rule) {
  // Messages quote values capped to a few dozen characters: a whole message stays within a
  // terminal screen whatever the input holds.
  constexpr std::size_t kMessageBound = 800;
  try {
    read();
    ADD_FAILURE() << "no error; expected " << field << ": " << rule;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), file);
    EXPECT_NE(e.field().find(field), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(rule), std::string::npos) << e.what();
    EXPECT_LE(std::string(e.what()).size(), kMessageBound) << e.what();
  }
}

struct Refusal {
  std::string text;
  std::string field, rule;
};

/// Every refused dialect and class of bad CSV with the words its message must hold. The texts
/// have the columns t, x, y that user paths read; logs read them with path_format().
std::vector<Refusal> refusals() {
  using namespace std::string_literals;
  const std::string huge(1 << 20, '7');  // a 1 MB field
  return {
      {"", "", "empty file"},
      {"# only a comment\n\n", "", "no header row"},
      {"t;x;y\n0;1,25;0\n", "line 2, column x", "decimal comma"},
      {"t\tx\ty\n0\t0\t0,5\n", "line 2, column y", "decimal comma"},
      {"0,0,0\n1,1,1\n", "line 1",
       "no header line: the first line holds numbers; add a header naming the columns"},
      {"# no header, decimal commas\n0;1,5;2,25\n", "line 2", "no header line"},
      {"\xFF\xFEt\0,\0x\0"s, "", "UTF-16"},
      {"t\0,\0x\0,\0y\0\n\0"s, "", "UTF-16"},
      {"\xFF\xFE\0\0t\0\0\0"s, "", "UTF-32"},
      {"\x1F\x8B\x08\0"s, "", "gzip"},
      {"PK\x03\x04rest"s, "", "ZIP"},
      {"t,x\0,y\n"s, "byte 4", "binary data"},
      {"t,x,y\r0,0,0\r1,1,1\r", "", "bare CR"},
      {"t x y\n0 0 0\n", "line 1", "space-separated or fixed-width"},
      {"# fixed width\n     t     x     y\n", "line 2", "space-separated or fixed-width"},
      {"t,x;y\n", "line 1", "ambiguous delimiter"},
      {"\"t,x,y\n", "line 1", "unclosed quote"},
      {"\"t\"x,x,y\n", "line 1", "text after the closing quote"},
      {"t,x,y\n0,0,\"1\n", "line 2, column y", "unclosed quote"},
      {"t,x,y,t\n", "line 1, column t", "column named twice"},
      {"t,,x,y\n", "line 1", "header field 2 is empty"},
      {"t,x,y\n", "line 1", "a header but no data rows"},
      {"t,x,y\n0,0\n", "line 2", "as many fields as the header (3, line 1)"},
      {"t,x,y\n0,0,0,5\n", "line 2", "decimal comma"},
      {"t,x,y\n0,\"0,5\",0\n", "line 2, column x",
       "decimal comma: feedtune reads numbers with a decimal point ('1.25'); export the file "
       "with a decimal point"},
      {"t,x,y\n0,1e400,0\n", "line 2, column x", "out of range"},
      {"t,x,y\n-1e999,0,0\n", "line 2, column t", "out of range"},
      {"t,x,y\n0,nan,0\n", "line 2, column x", "must be finite"},
      {"t,x,y\n0,0,-inf\n", "line 2, column y", "must be finite"},
      {"t,x,y\n0,,0\n", "line 2, column x", "missing value"},
      {"t,x,y\n0,0," + huge + "x\n", "line 2, column y", "not a number"},
  };
}

/// Logs read like user paths: position x, force y.
LogFormat path_format() {
  LogFormat f = small_format();
  f.axes = {AxisColumns{"x", "x", "y", "", 0.0, ""}};
  return f;
}

TEST(CsvDialectTest, EveryRefusedDialectIsNamedForLogsAndUserPaths) {
  for (const Refusal& r : refusals()) {
    SCOPED_TRACE(quote_for_message(r.text));
    expect_refusal([&] { parse_motion_log(r.text, "log.csv", path_format()); }, "log.csv", r.field,
                   r.rule);
    // The same reader under user paths: the same message.
    expect_refusal([&] { parse_user_path(r.text, "path.csv"); }, "path.csv", r.field, r.rule);
  }
  // The same refusals from files.
  const std::string file = testing::TempDir() + "/feedtune_csv_dialect_refusal.csv";
  for (const Refusal& r : refusals()) {
    if (r.rule != "decimal comma" && r.rule.find("no header line") == std::string::npos) continue;
    std::ofstream(file, std::ios::binary) << r.text;
    expect_refusal([&] { read_motion_log(file, path_format()); }, file, r.field, r.rule);
    expect_refusal([&] { load_user_path(file); }, file, r.field, r.rule);
  }
  std::remove(file.c_str());
}

TEST(CsvDialectTest, AGivenDelimiterIsUsedAndAWrongOneNamed) {
  const std::string semicolons = redialect(simulator_log(6), ';', "\n", "", false);
  LogFormat f = small_format();
  f.delimiter = ',';
  expect_refusal([&] { parse_motion_log(semicolons, "log.csv", f); }, "log.csv", "line 1",
                 "the header has no ',' (the delimiter --delimiter gives) but 11 ';'");
  expect_refusal(
      [&] {
        parse_user_path("t;x;y\n", "p.csv", CsvDialect{'\t', "\"delimiter\""});
      },
      "p.csv", "line 1", "the header has no tab (the delimiter \"delimiter\" gives)");
  // A given delimiter settles what detection would call ambiguous.
  f.delimiter = ';';
  EXPECT_EQ(
      parse_motion_log("t;pos_x;force_x;a,b\n0;0;0;1\n1;1;1;2\n2;2;2;3\n", "log.csv", f).samples(),
      3);
  f.delimiter = '|';
  EXPECT_NE(validate(f).find("delimiter"), std::string::npos);
  EXPECT_EQ(delimiter_from_name("tab"), '\t');
  EXPECT_EQ(delimiter_from_name("auto"), '\0');
  EXPECT_EQ(delimiter_from_name(";"), ';');
  EXPECT_FALSE(delimiter_from_name("|"));
}

TEST(CsvDialectTest, UserPathsReadEveryDialectLikeLogs) {
  std::string plain = "# a square-ish path\nt,x,y,note\n";
  for (int k = 0; k < 8; ++k)
    plain += fmt::format("{},{},{},p{}\n", 0.1 * k, 1e-3 * k, 2e-3 * k * k, k);
  const TrajectoryPtr reference = parse_user_path(plain, "p.csv");
  const std::string bom = "\xEF\xBB\xBF";
  for (const std::string& text :
       {redialect(plain, ';', "\r\n", bom, false), redialect(plain, '\t', "\n", "", false),
        bom + "\"t\",\"X\",\"y\",\"note\"\n" + plain.substr(plain.find('\n', 25) + 1)}) {
    const TrajectoryPtr path = parse_user_path(text, "p.csv");
    ASSERT_DOUBLE_EQ(path->duration(), reference->duration());
    for (const double t : {0.0, 0.15, 0.33, 0.7}) {
      EXPECT_EQ(path->evaluate(t).position, reference->evaluate(t).position) << t;
    }
  }
}

TEST(CsvDialectTest, ValuesInMessagesAreCapped) {
  EXPECT_EQ(quote_for_message("1,25"), "'1,25'");
  EXPECT_EQ(quote_for_message(std::string("a\0b", 3)), "'a\\x00b'");
  const std::string capped = quote_for_message(std::string(100000, 'x'));
  EXPECT_LT(capped.size(), 80u);
  EXPECT_NE(capped.find("(100000 characters)"), std::string::npos);
  // A 100 kB column name: the missing-column message lists the header capped.
  const std::string wide = "t," + std::string(100000, 'p') + ",force_x\n0,0,0\n";
  expect_refusal([&] { parse_motion_log(wide, "log.csv", small_format()); }, "log.csv", "line 1",
                 "no pos_x or pos_y column");
}

// A header of 10^5 columns (a fuzzer's input, a mis-exported wide table): the first repeated
// name is reported, and a distinct one is read.
TEST(CsvDialectTest, AWideHeaderIsReadAndItsRepeatedNameFound) {
  constexpr int kColumns = 100000;
  std::string header = "t,x,y";
  for (int i = 0; i < kColumns; ++i) header += fmt::format(",c{}", i);
  CsvReader wide(header + "\n", "wide.csv");
  EXPECT_EQ(wide.columns(), static_cast<std::size_t>(kColumns + 3));
  EXPECT_EQ(wide.find("c99999"), static_cast<std::size_t>(kColumns + 2));
  expect_refusal([&] { CsvReader(header + ",c7,x,c5\n", "wide.csv"); }, "wide.csv",
                 "line 1, column c7", "column named twice");
}

// read_text_file, which every reader of input files uses: a clear reason for each file that
// cannot be read, never an exception of another type (a directory gave std::bad_alloc).
TEST(TextFileTest, NamesWhyAFileCannotBeRead) {
  const std::filesystem::path dir =
      std::filesystem::path(testing::TempDir()) / "feedtune_text_file_test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir / "logs.csv");
  const std::string file = (dir / "plain.csv").string();
  std::ofstream(file) << "t\n";
  const std::string directory = (dir / "logs.csv").string();
  expect_refusal([&] { read_text_file(directory); }, directory, "", "is a directory");
  expect_refusal([&] { read_motion_log(directory, small_format()); }, directory, "",
                 "cannot open the log: it is a directory");
  expect_refusal([&] { load_user_path(directory); }, directory, "",
                 "cannot open the user path: it is a directory");
  const std::string missing = (dir / "missing.csv").string();
  expect_refusal([&] { read_text_file(missing); }, missing, "", "no such file");
  const std::string through = file + "/x.csv";
  expect_refusal([&] { read_text_file(through); }, through, "", "a part of the path is a file");
  EXPECT_EQ(read_text_file(file), "t\n");
  if (geteuid() != 0) {  // root reads any file: no permission problem to show
    std::filesystem::permissions(file, std::filesystem::perms::none);
    expect_refusal([&] { read_text_file(file); }, file, "", "permission denied");
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace feedtune
