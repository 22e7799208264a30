// CSV dialects through the binary: `feedtune identify` reads a ';'-separated, BOM-prefixed,
// quoted-header CRLF log exactly like the plain one; a decimal-comma log, a header-less log, a
// directory and a wrong --delimiter exit 2 naming the dialect with nothing written; a user path
// in a ';' CSV simulates exactly like the ',' one.

#include "cli_support.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace feedtune {
namespace {

namespace fs = std::filesystem;
using feedtune::testing::CommandResult;
using feedtune::testing::run_feedtune;

const std::string kSource = FEEDTUNE_SOURCE_DIR;

std::string read_bytes(const std::string& file) { return feedtune::testing::file_bytes(file); }

/// `text` with every ',' replaced by `delimiter`, the header names quoted, `eol` line ends and
/// `prefix` (a byte-order mark) first. The header is the first line not starting with '#'.
std::string redialect(const std::string& text, char delimiter, const std::string& eol,
                      const std::string& prefix) {
  std::string out = prefix;
  std::istringstream in(text);
  bool header = true;
  for (std::string line; std::getline(in, line);) {
    std::string converted;
    const bool is_header = header && !line.empty() && line.front() != '#';
    if (is_header) {
      converted = "\"";
      for (const char ch : line)
        converted += ch == ',' ? std::string("\"") + delimiter + "\"" : std::string(1, ch);
      converted += "\"";
      header = false;
    } else {
      for (const char ch : line) converted += ch == ',' ? delimiter : ch;
    }
    out += converted + eol;
  }
  return out;
}

/// `j` without the keys that name files or time the run.
nlohmann::json without_names_and_times(nlohmann::json j) {
  if (j.is_object()) {
    j.erase("file");
    j.erase("wall_time_s");
  }
  if (j.is_structured()) {
    for (auto& child : j) child = without_names_and_times(child);
  }
  return j;
}

using feedtune::testing::snapshot;

class CsvDialectCliTest : public feedtune::testing::ScratchDirTest {
 protected:
  CsvDialectCliTest() : ScratchDirTest("feedtune_csv_dialect_") {}

  /// A log of the shipped identification scenario (what `feedtune simulate --log` writes).
  std::string simulator_log() {
    const CommandResult sim = run_feedtune(
        "simulate " + kSource + "/scenarios/identification/pd_butterfly_20khz.json -q -o " +
        path("sim.json") + " --log " + path("plain.csv"));
    EXPECT_EQ(sim.exit_code, 0) << sim.output;
    return path("plain.csv");
  }

  /// Runs `args` (which must make feedtune refuse its input), and checks exit code 2, one
  /// "feedtune: error:" line holding every one of `names`, and no file created or changed.
  void expect_refused(const std::string& args, const std::vector<std::string>& names) {
    const auto before = snapshot(dir_);
    const CommandResult r = run_feedtune(args);
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.output;
    EXPECT_EQ(r.output.rfind("feedtune: error: ", 0), 0u) << r.output;
    EXPECT_EQ(r.output.find('\n'), r.output.size() - 1) << "one line:\n" << r.output;
    for (const std::string& name : names) {
      EXPECT_NE(r.output.find(name), std::string::npos) << "missing '" << name << "' in\n"
                                                        << r.output;
    }
    EXPECT_EQ(snapshot(dir_), before) << args;
  }
};

TEST_F(CsvDialectCliTest, IdentifyReadsASemicolonBomQuotedHeaderLogLikeThePlainOne) {
  const std::string plain = simulator_log();
  const std::string semicolon =
      write("semicolon.csv", redialect(read_bytes(plain), ';', "\r\n", "\xEF\xBB\xBF"));
  ASSERT_EQ(read_bytes(semicolon).substr(0, 14), "\xEF\xBB\xBF\"t\";\"ref_x\"");
  const CommandResult a =
      run_feedtune("identify " + plain + " -q --estimator equation -o " + path("plain.json"));
  ASSERT_EQ(a.exit_code, 0) << a.output;
  const nlohmann::json x = feedtune::testing::read_json(path("plain.json"));
  ASSERT_TRUE(x.contains("plant"));
  for (const std::string& options : {std::string(), std::string(" --delimiter ';'")}) {
    SCOPED_TRACE(options);
    const CommandResult b = run_feedtune("identify " + semicolon + options +
                                         " -q --estimator equation -o " + path("semicolon.json"));
    ASSERT_EQ(b.exit_code, 0) << b.output;
    const nlohmann::json y = feedtune::testing::read_json(path("semicolon.json"));
    // The same numbers parsed: the same estimates, intervals and fit, bit for bit (all but
    // the log's name and the run times).
    for (const char* block : {"plant", "disturbances", "estimators", "uncertainty"}) {
      EXPECT_TRUE(without_names_and_times(x[block]) == without_names_and_times(y[block])) << block;
    }
    EXPECT_EQ(read_bytes(path("plain_validation.csv")),
              read_bytes(path("semicolon_validation.csv")));
    // Both go: a validation log whose results are gone is of unknown provenance, and the
    // next run would (rightly) refuse to replace it.
    fs::remove(path("semicolon.json"));
    fs::remove(path("semicolon_validation.csv"));
  }
}

TEST_F(CsvDialectCliTest, IdentifyRefusesADecimalCommaAHeaderlessLogAndADirectory) {
  // Small logs with the columns of both commands (identify: x and y; identify-gantry: x1, x2,
  // y): the refusals come while reading, before any fit.
  const std::string header = "t,pos_x,force_x,pos_x1,force_x1,pos_x2,force_x2,pos_y,force_y\n";
  std::string rows;
  for (int k = 1; k < 300; ++k) {
    rows += std::to_string(k) + "e-4," + std::to_string(k) + ".5e-6,1.25,0,0,0,0,0,0\n";
  }
  const std::string decimal_comma =
      write("decimal_comma.csv", redialect(header, ';', "\n", "") + "0,5e-4;0;1,25;0;0;0;0;0;0\n" +
                                     redialect(rows, ';', "\n", ""));
  const std::string headerless = write("headerless.csv", rows);
  write("good.csv", header + rows);
  fs::create_directories(path("logs.csv"));
  const std::string out = path("out.json");
  for (const char* command : {"identify", "identify-gantry"}) {
    SCOPED_TRACE(command);
    expect_refused(
        std::string(command) + " " + decimal_comma + " -o " + out,
        {decimal_comma, "line 2, column t", "'0,5e-4'", "decimal comma", "decimal point", "sed"});
    expect_refused(std::string(command) + " " + headerless + " -o " + out,
                   {headerless, "line 1",
                    "no header line: the first line holds numbers; add a header naming the "
                    "columns"});
    expect_refused(std::string(command) + " " + path("logs.csv") + " -o " + out,
                   {path("logs.csv"), "is a directory"});
    expect_refused(std::string(command) + " " + path("good.csv") + " --delimiter ';' -o " + out,
                   {path("good.csv"), "line 1", "no ';'", "--delimiter", "8 ','"});
    // CLI11 refuses a value that is not a delimiter (its own message format).
    const auto before = snapshot(dir_);
    const CommandResult r =
        run_feedtune(std::string(command) + " " + path("good.csv") + " --delimiter '|' -o " + out);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find("--delimiter: expected auto, ',', ';' or tab"), std::string::npos)
        << r.output;
    EXPECT_EQ(snapshot(dir_), before);
  }
  const CommandResult help = run_feedtune("identify-gantry --help");
  EXPECT_NE(help.output.find("--delimiter"), std::string::npos) << help.output;
}

// Every command reads its input through read_text_file: a directory (which gave std::bad_alloc,
// exit 1) and a missing file are refused with the reason.
TEST_F(CsvDialectCliTest, EveryCommandNamesADirectoryOrAMissingInput) {
  fs::create_directories(path("input.json"));
  for (const char* command :
       {"simulate", "batch", "tune", "trials", "identify", "identify-gantry"}) {
    SCOPED_TRACE(command);
    expect_refused(std::string(command) + " " + path("input.json") + " -o " + path("out.json"),
                   {path("input.json"), "cannot open", "it is a directory"});
    expect_refused(std::string(command) + " " + path("missing.json") + " -o " + path("out.json"),
                   {path("missing.json"), "cannot open", "no such file"});
  }
}

TEST_F(CsvDialectCliTest, AUserPathInASemicolonCsvSimulatesLikeTheCommaOne) {
  fs::copy_file(kSource + "/scenarios/figure_eight.csv", path("figure_eight.csv"));
  const std::string semicolon =
      write("figure_eight_semicolon.csv",
            redialect(read_bytes(path("figure_eight.csv")), ';', "\r\n", "\xEF\xBB\xBF"));
  nlohmann::json scenario =
      nlohmann::json::parse(read_bytes(kSource + "/scenarios/user_path.json"));
  const std::string plain_scenario = write("plain.json", scenario);
  scenario["trajectory"]["file"] = "figure_eight_semicolon.csv";
  const std::string detected = write("detected.json", scenario);
  scenario["trajectory"]["delimiter"] = ";";
  const std::string given = write("given.json", scenario);

  const auto simulate = [&](const std::string& file, const std::string& stem) {
    const CommandResult r =
        run_feedtune("simulate " + file + " -q -o " + path(stem + "_result.json") + " --log " +
                     path(stem + "_log.csv"));
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return feedtune::testing::read_json(path(stem + "_result.json"))["runs"][0]["metrics"];
  };
  const nlohmann::json reference = simulate(plain_scenario, "plain");
  EXPECT_EQ(simulate(detected, "detected"), reference);
  EXPECT_EQ(simulate(given, "given"), reference);
  EXPECT_EQ(read_bytes(path("detected_log.csv")), read_bytes(path("plain_log.csv")));
  EXPECT_EQ(read_bytes(path("given_log.csv")), read_bytes(path("plain_log.csv")));

  // A delimiter the file does not use, one that is not a delimiter, a decimal-comma path.
  scenario["trajectory"]["delimiter"] = ",";
  const std::string wrong = write("wrong.json", scenario);
  expect_refused("simulate " + wrong + " -o " + path("never.json"),
                 {semicolon, "line 2", "no ','", "/trajectory/delimiter"});
  scenario["trajectory"]["delimiter"] = "|";
  const std::string bad = write("bad.json", scenario);
  expect_refused("simulate " + bad + " -o " + path("never.json"),
                 {bad, "/trajectory/delimiter", "|"});
  std::string comma_decimals = read_bytes(semicolon);
  for (char& ch : comma_decimals) {
    if (ch == '.') ch = ',';
  }
  write("figure_eight_semicolon.csv", comma_decimals);
  scenario["trajectory"]["delimiter"] = "auto";
  const std::string decimal = write("decimal.json", scenario);
  expect_refused("simulate " + decimal + " -o " + path("never.json"),
                 {semicolon, "line 3, column", "decimal comma"});
}

}  // namespace
}  // namespace feedtune
