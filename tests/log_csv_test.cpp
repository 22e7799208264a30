// Motion-log CSV reader: the simulator's layout, real-world column mappings and units, and one
// clear error (file, line, column, value, rule) for every class of bad log.

#include "io/log_csv.h"
#include "core/input_error.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>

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
  const std::string file = dir + "/feedtune_log_csv_file.csv", fifo = dir + "/feedtune_log_csv_fifo.csv";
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
               "line 3, column pos_x", "out of the range");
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

}  // namespace
}  // namespace feedtune
