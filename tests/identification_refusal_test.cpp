// Identification refuses what it cannot fit (README, "System identification": "Position
// jumps", "Failed fits"), through the binary for both `feedtune identify` and
// `feedtune identify-gantry`: a position no motion explains is refused with its line and
// column (exit 2, nothing written) or cut out with --drop-outliers; a fit that does not
// converge or cannot tell its parameters apart is a failed result (status, reasons, no block,
// exit 3; --accept-failed writes the block and exits 0); the solver libraries print nothing on
// stdout, nothing at all with -q.

#include "cli_support.h"
#include "identification/estimation_support.h"
#include "identification/log_screening.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <algorithm>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace feedtune {
namespace {

namespace fs = std::filesystem;
using testing::CommandResult;
using testing::run_feedtune;

std::string read_file(const fs::path& p) { return testing::file_bytes(p); }

using feedtune::testing::snapshot;

/// Runs feedtune with stderr discarded: what it prints on stdout alone.
std::string stdout_of(const std::string& args) {
  return feedtune::testing::stdout_of(std::string(FEEDTUNE_BINARY) + " " + args + " 2>/dev/null");
}

/// A CSV as header and rows of fields.
struct Csv {
  std::string header;
  std::vector<std::string> names;
  std::vector<std::vector<std::string>> rows;
  std::size_t column(const std::string& name) const {
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (names[i] == name) return i;
    }
    ADD_FAILURE() << "no column " << name;
    return 0;
  }
  std::string text() const {
    std::string t = header + "\n";
    for (const auto& r : rows) {
      for (std::size_t i = 0; i < r.size(); ++i) t += (i ? "," : "") + r[i];
      t += "\n";
    }
    return t;
  }
};

Csv parse_csv(const std::string& text) {
  Csv c;
  std::istringstream in(text);
  std::getline(in, c.header);
  std::istringstream h(c.header);
  for (std::string f; std::getline(h, f, ',');) c.names.push_back(f);
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> fields;
    std::istringstream l(line);
    for (std::string f; std::getline(l, f, ',');) fields.push_back(f);
    c.rows.push_back(fields);
  }
  return c;
}

// Shared logs, made once: the shipped identification scenario at five times its speed (a 2 s
// butterfly period), 0.9 s (both axes reverse) and 0.53 s (x never reverses).
class IdentificationRefusalTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // One folder per process: CTest runs each test in a process of its own, two at a time,
    // and a folder shared by name would be wiped by the other's set-up.
    dir_ =
        fs::temp_directory_path() / ("feedtune_identification_refusal_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    nlohmann::json scenario = testing::read_json(
        std::string(FEEDTUNE_SOURCE_DIR) + "/scenarios/identification/pd_butterfly_20khz.json");
    scenario["trajectory"]["period_s"] = 2.0;
    for (const auto& [name, duration] : {std::pair{"good", 0.9}, {"oneway", 0.53}}) {
      scenario["name"] = name;
      scenario["duration_s"] = duration;
      const std::string file = (dir_ / (std::string(name) + ".json")).string();
      std::ofstream(file) << scenario.dump(2);
      const CommandResult r = run_feedtune(
          "simulate " + file + " -q -o " + (dir_ / (std::string(name) + "_sim.json")).string() +
          " --log-every 1 --log " + (dir_ / (std::string(name) + ".csv")).string());
      ASSERT_EQ(r.exit_code, 0) << r.output;
    }
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }

  /// A fresh folder per test.
  void SetUp() override {
    work_ = dir_ / ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(work_);
    fs::create_directories(work_);
  }
  void TearDown() override { fs::remove_all(work_); }
  std::string copy(const std::string& log) const {
    fs::copy_file(dir_ / log, work_ / log);
    return (work_ / log).string();
  }
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(work_ / name, std::ios::binary) << text;
    return (work_ / name).string();
  }
  std::string path(const std::string& name) const { return (work_ / name).string(); }

  static fs::path dir_;
  fs::path work_;
};

fs::path IdentificationRefusalTest::dir_;

/// The plant block and the fit blocks a failed fit must not offer.
void expect_no_plant(const nlohmann::json& doc) {
  EXPECT_FALSE(doc.contains("plant"));
  EXPECT_FALSE(doc.contains("disturbances"));
  EXPECT_FALSE(doc.contains("uncertainty"));
}

TEST_F(IdentificationRefusalTest, AGoodLogIdentifiesWithStatusOkAndNoSolverChatter) {
  const std::string log = copy("good.csv");
  const CommandResult r = run_feedtune("identify " + log + " -o " + path("id.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output.find("InitGoogleLogging"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("FAILED"), std::string::npos) << r.output;
  const nlohmann::json doc = testing::read_json(path("id.json"));
  EXPECT_EQ(doc["schema_version"], 2);
  EXPECT_EQ(doc["status"], "ok");
  EXPECT_TRUE(doc["reasons"].empty());
  EXPECT_FALSE(doc["accepted_failed"].get<bool>());
  ASSERT_TRUE(doc.contains("plant"));
  for (const auto& e : doc["estimators"]) {
    EXPECT_EQ(e["status"], "ok") << e["estimator"];
    for (const auto& a : e["axes"]) {
      // Far above the tolerance: the direction it flags is determined here.
      EXPECT_GT(a["covariance"]["identifiability"].get<double>(), 100 * kIdentifiabilityTolerance)
          << e["estimator"] << " " << a["axis"];
    }
  }
  // The log is the encoder's reading (meas_*, 0.5 um counts): the simulation error's residual is
  // not white, so its intervals carry the systematic component, and the summary says so.
  EXPECT_EQ(doc["log_format"]["axes"][0]["position_column"], "meas_x");
  EXPECT_NE(r.output.find("intervals: the residual is not white"), std::string::npos) << r.output;
  for (const auto& e : doc["estimators"]) {
    const bool simulation = e["estimator"] == "simulation_error";
    for (const auto& a : e["axes"]) {
      EXPECT_EQ(a["covariance"]["systematic_component"].get<bool>(), simulation) << a["axis"];
      for (const auto& [name, p] : a["parameters"].items()) {
        const double sandwich = p["standard_error_sandwich"].get<double>();
        const double systematic = p["systematic_error"].get<double>();
        EXPECT_DOUBLE_EQ(p["standard_error"].get<double>(), std::hypot(sandwich, systematic))
            << name;
        if (!simulation) {
          EXPECT_EQ(systematic, 0.0) << name;
        }
      }
    }
  }
  // The plant the simulator ran (paper 000 +10% mass), 25 N and -15 N bias.
  constexpr double kRecovery = 1e-3;  // relative; these logs identify to ~1e-5
  EXPECT_NEAR(doc["disturbances"][0]["force_n"].get<double>(), 25.0, 25.0 * kRecovery);
  EXPECT_NEAR(doc["disturbances"][1]["force_n"].get<double>(), -15.0, 15.0 * kRecovery);

  const CommandResult quiet = run_feedtune("identify " + log + " -q -o " + path("quiet.json"));
  EXPECT_EQ(quiet.exit_code, 0);
  EXPECT_EQ(quiet.output, "");
}

TEST_F(IdentificationRefusalTest, APositionJumpIsRefusedWithItsLineAndColumnForBothCommands) {
  const Csv good = parse_csv(read_file(dir_ / "good.csv"));
  // The class: a reading of 1e308, a spike of 3 mm on y, an encoder slip of +1 mm on x that
  // stays. Row r of the CSV is on line r + 2.
  struct Case {
    const char* name;
    const char* column;
    std::size_t row;
    double offset;  // added to the reading (at the row only, or from it on)
    bool stays;
  };
  for (const Case& c :
       {Case{"huge", "meas_x", 5000, 1e308, false}, Case{"spike", "meas_y", 9000, 3e-3, false},
        Case{"slip", "meas_x", 12000, 1e-3, true}}) {
    SCOPED_TRACE(c.name);
    Csv bad = good;
    const std::size_t col = bad.column(c.column);
    for (std::size_t r = c.row; r < (c.stays ? bad.rows.size() : c.row + 1); ++r) {
      const double v = std::stod(bad.rows[r][col]);
      bad.rows[r][col] = c.offset > 1e300 ? "1e308" : fmt::format("{:.12g}", v + c.offset);
    }
    const std::string log = write(std::string(c.name) + ".csv", bad.text());
    const std::string earlier = write("earlier.json", "{\"keep\": true}\n");
    const auto before = snapshot(work_);
    const std::string line = "line " + std::to_string(c.row + 2) + ", column " + c.column;
    // --force: the earlier file may be replaced, so only the jump refusal keeps it intact.
    const CommandResult r = run_feedtune("identify " + log + " --force -o " + earlier);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find(log + ": " + line), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("position jump"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("--drop-outliers"), std::string::npos) << r.output;
    EXPECT_EQ(snapshot(work_), before);
  }

  // The gantry reads its logs through the same screening.
  const CommandResult trials =
      run_feedtune("trials " + std::string(FEEDTUNE_SOURCE_DIR) +
                   "/scenarios/identification/gantry_circle_c1.json -q -o " + path("trials.json") +
                   " --log " + path("gantry.csv"));
  ASSERT_EQ(trials.exit_code, 0) << trials.output;
  Csv gantry = parse_csv(read_file(path("gantry.csv")));
  gantry.rows[700][gantry.column("meas_x2")] = "-1e308";  // the encoder column it fits
  const std::string log = write("gantry_bad.csv", gantry.text());
  const auto before = snapshot(work_);
  const CommandResult r = run_feedtune("identify-gantry " + log + " -o " + path("g.json"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(log + ": line 702, column meas_x2"), std::string::npos) << r.output;
  EXPECT_EQ(snapshot(work_), before);
}

TEST_F(IdentificationRefusalTest, DropOutliersCutsTheLogAndFitsThePiecesAsBefore) {
  const std::string clean = copy("good.csv");
  Csv bad = parse_csv(read_file(clean));
  bad.rows[6000][bad.column("meas_x")] = "1e308";  // the encoder column identify fits
  const std::string log = write("bad.csv", bad.text());
  ASSERT_EQ(run_feedtune("identify " + clean + " -q -o " + path("clean.json")).exit_code, 0);
  const CommandResult r =
      run_feedtune("identify " + log + " --drop-outliers -o " + path("dropped.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json doc = testing::read_json(path("dropped.json"));
  const nlohmann::json ref = testing::read_json(path("clean.json"));
  EXPECT_EQ(doc["status"], "ok");
  // Two pieces (lines 2-6001 and 6003-), the bad sample dropped.
  ASSERT_EQ(doc["logs"].size(), 2u);
  EXPECT_EQ(doc["logs"][0]["file"], log + " (lines 2-6001)");
  EXPECT_EQ(doc["logs"][0]["samples"].get<int>() + doc["logs"][1]["samples"].get<int>(),
            ref["logs"][0]["samples"].get<int>() - 1);
  bool noted = false;
  for (const auto& n : doc["notes"])
    noted =
        noted || n.get<std::string>().find("1 sample(s) in pieces shorter") != std::string::npos;
  EXPECT_TRUE(noted) << doc["notes"];
  // One sample of 18,000 fewer and one more initial state: the same plant within what two
  // fits of true positions differ by.
  constexpr double kSameFit = 1e-5;  // relative
  for (std::size_t i = 0; i < 2; ++i) {
    for (const char* key : {"mass_kg", "viscous_n_s_per_m", "coulomb_n"}) {
      const double a = doc["plant"]["axes"][i][key].get<double>();
      const double b = ref["plant"]["axes"][i][key].get<double>();
      EXPECT_NEAR(a, b, kSameFit * b) << key;
    }
  }
}

TEST_F(IdentificationRefusalTest, AnAxisThatNeverReversesIsAFailedFitNamingCoulombAndBias) {
  const std::string log = copy("oneway.csv");
  const std::string earlier = write("earlier.json", "{\"keep\": true}\n");
  const auto before = snapshot(work_);
  const CommandResult r = run_feedtune("identify " + log + " -o " + path("id.json"));
  EXPECT_EQ(r.exit_code, 3) << r.output;
  bool printed = false;  // one line naming both, in either order
  std::istringstream lines(r.output);
  for (std::string line; std::getline(lines, line);) {
    printed = printed || (line.find("FAILED (rank_deficient): axis x:") != std::string::npos &&
                          line.find("coulomb_n") != std::string::npos &&
                          line.find("bias_n") != std::string::npos);
  }
  EXPECT_TRUE(printed) << r.output;
  EXPECT_NE(r.output.find("no plant block written"), std::string::npos) << r.output;
  // Only the new results and their validation log were added.
  auto after = snapshot(work_);
  EXPECT_EQ(after.erase("id.json") + after.erase("id_validation.csv"), 2u);
  EXPECT_EQ(after, before);

  const nlohmann::json doc = testing::read_json(path("id.json"));
  EXPECT_EQ(doc["status"], "failed");
  expect_no_plant(doc);
  bool named = false;
  for (const auto& reason : doc["reasons"]) {
    if (reason["reason"] != "rank_deficient") continue;
    const auto names = reason["parameters"].get<std::vector<std::string>>();
    named = names.size() == 2 &&
            std::find(names.begin(), names.end(), "coulomb_n") != names.end() &&
            std::find(names.begin(), names.end(), "bias_n") != names.end();
  }
  EXPECT_TRUE(named) << doc["reasons"];
  // Per estimator and axis (y reverses once, too close to the log's end to identify either).
  for (const auto& e : doc["estimators"]) {
    EXPECT_EQ(e["status"], "failed") << e["estimator"];
    EXPECT_EQ(e["axes"][0]["status"], "failed") << e["estimator"];
    EXPECT_LT(e["axes"][0]["covariance"]["identifiability"].get<double>(),
              kIdentifiabilityTolerance)
        << e["estimator"];
  }

  // Quiet: nothing printed at all, the same exit code.
  const CommandResult quiet = run_feedtune("identify " + log + " -q -o " + path("quiet.json"));
  EXPECT_EQ(quiet.exit_code, 3);
  EXPECT_EQ(quiet.output, "");

  // Accepted: the blocks written, the status still failed.
  const CommandResult accepted =
      run_feedtune("identify " + log + " -q --accept-failed -o " + path("accepted.json"));
  EXPECT_EQ(accepted.exit_code, 0) << accepted.output;
  const nlohmann::json acc = testing::read_json(path("accepted.json"));
  EXPECT_EQ(acc["status"], "failed");
  EXPECT_TRUE(acc["accepted_failed"].get<bool>());
  EXPECT_TRUE(acc.contains("plant"));
  EXPECT_EQ(acc["reasons"], doc["reasons"]);
}

TEST_F(IdentificationRefusalTest, SolverLibrariesNeverWriteToStdoutAndQuietSilencesThem) {
  // Positions scaled by 1e306: no jump (the screening is scale-free), but the fit overflows,
  // which makes Ceres and CHOLMOD complain.
  Csv huge = parse_csv(read_file(dir_ / "good.csv"));
  const std::size_t col = huge.column("meas_x");
  for (auto& row : huge.rows) row[col] = fmt::format("{:.12g}", std::stod(row[col]) * 1e306);
  const std::string log = write("huge.csv", huge.text());
  const std::string args = "identify " + log + " --axes x -o " + path("id.json");
  const CommandResult r = run_feedtune(args);
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_EQ(r.output.find("InitGoogleLogging"), std::string::npos) << r.output;
  const std::string out = stdout_of(args);
  for (const char* library : {"CHOLMOD", "cholmod", "ceres:", "residual_block"})
    EXPECT_EQ(out.find(library), std::string::npos) << library << "\n" << out;
  const CommandResult quiet = run_feedtune(args + " -q");
  EXPECT_EQ(quiet.exit_code, 3);
  EXPECT_EQ(quiet.output, "");
  expect_no_plant(testing::read_json(path("id.json")));
}

TEST_F(IdentificationRefusalTest, AGantryFitThatDoesNotConvergeIsFailed) {
  const CommandResult trials =
      run_feedtune("trials " + std::string(FEEDTUNE_SOURCE_DIR) +
                   "/scenarios/identification/gantry_circle_c1.json -q -o " + path("trials.json") +
                   " --log " + path("gantry.csv"));
  ASSERT_EQ(trials.exit_code, 0) << trials.output;
  // 0.4 s of the log, and one Levenberg-Marquardt iteration: not converged.
  std::istringstream in(read_file(path("gantry.csv")));
  std::string text;
  int lines = 0;
  for (std::string line; lines < 8001 && std::getline(in, line); ++lines) text += line + "\n";
  const std::string log = write("short.csv", text);
  const std::string args =
      "identify-gantry " + log + " --threads 2 --max-iterations 1 -o " + path("g.json");
  const CommandResult r = run_feedtune(args);
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("FAILED (no_convergence)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("no gantry block written"), std::string::npos) << r.output;
  const nlohmann::json doc = testing::read_json(path("g.json"));
  EXPECT_EQ(doc["schema_version"], 2);
  EXPECT_EQ(doc["status"], "failed");
  ASSERT_FALSE(doc["reasons"].empty());
  EXPECT_EQ(doc["reasons"][0]["reason"], "no_convergence");
  EXPECT_FALSE(doc.contains("gantry"));
  EXPECT_FALSE(doc["estimators"][1].contains("gantry"));
  EXPECT_EQ(doc["estimators"][0]["status"], "ok");  // the equation error converged
  EXPECT_TRUE(doc["estimators"][0].contains("gantry"));

  const CommandResult accepted = run_feedtune(args + " -q --accept-failed");
  EXPECT_EQ(accepted.exit_code, 0) << accepted.output;
  EXPECT_EQ(accepted.output, "");
  const nlohmann::json acc = testing::read_json(path("g.json"));
  EXPECT_EQ(acc["status"], "failed");
  EXPECT_TRUE(acc["accepted_failed"].get<bool>());
  EXPECT_TRUE(acc.contains("gantry"));
}

// The rule itself, on logs no simulator writes: fast real moves are not jumps, in any unit.
MotionLog one_axis(const std::vector<double>& x) {
  MotionLog log;
  log.file = "synthetic";
  log.sample_time_s = 1e-3;
  AxisRecord a;
  a.axis = "x";
  a.position_m = x;
  a.force_n.assign(x.size(), 0.0);
  log.axes.push_back(a);
  for (std::size_t k = 0; k < x.size(); ++k) log.time_s.push_back(1e-3 * static_cast<double>(k));
  return log;
}

TEST(PositionJumpRule, FastMovesAndQuantisedStandstillAreNotJumps) {
  // At 1 kHz: standing still on a 1 um encoder with a one-count flicker, then a 1 mm move in
  // five samples (a stiff step response), then still again; the same in any unit.
  for (const double unit : {1.0, 1e-3, 1e6}) {
    std::vector<double> x(400, 0.0);
    x[50] = 1e-6;  // flicker
    const double move[] = {0.05e-3, 0.25e-3, 0.55e-3, 0.8e-3, 0.95e-3};
    for (std::size_t k = 200; k < x.size(); ++k) x[k] = k < 205 ? move[k - 200] : 1e-3;
    for (double& v : x) v *= unit;
    EXPECT_TRUE(find_position_jumps(one_axis(x)).empty()) << unit;
    // A glitch of 5 mm on the still axis, and during the move, are.
    std::vector<double> glitch = x;
    glitch[100] += 5e-3 * unit;
    glitch[203] += 5e-3 * unit;
    const std::vector<PositionJump> jumps = find_position_jumps(one_axis(glitch));
    ASSERT_EQ(jumps.size(), 4u) << unit;  // into and out of each
    EXPECT_EQ(jumps[0].sample, 100u);
    EXPECT_EQ(jumps[2].sample, 203u);
  }
}

TEST(PositionJumpRule, GaussianNoiseIsNotAJump) {
  // 1 um of white noise on an axis that stands still for 0.5 s, then moves at 0.1 m/s peak
  // (20 kHz): the largest noise step (about 8 sigma over 40,000 samples) stays far below ten
  // times its neighbours'.
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 1e-6);
  std::vector<double> x(40000);
  for (std::size_t k = 0; k < x.size(); ++k) {
    const double t = 5e-5 * static_cast<double>(k);
    x[k] = (t < 0.5 ? 0.0 : 0.1 / (2 * M_PI) * (1 - std::cos(2 * M_PI * (t - 0.5)))) + noise(rng);
  }
  EXPECT_TRUE(find_position_jumps(one_axis(x)).empty());
}

}  // namespace
}  // namespace feedtune
