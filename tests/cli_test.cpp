// System tests through the feedtune binary: every shipped scenario runs, bad input gets one
// clear error and exit code 2, and no output file is left behind or half-overwritten.

#include "cli_support.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/wait.h>

namespace {

namespace fs = std::filesystem;

using feedtune::testing::CommandResult;
using feedtune::testing::run_feedtune;

class CliTest : public feedtune::testing::ScratchDirTest {
 protected:
  CliTest() : ScratchDirTest("feedtune_cli_") {}
};

// A valid minimal scenario to mutate; short so each bad-input case is cheap.
const char* kMinimalScenario = R"({
  "name": "minimal",
  "sample_time_s": 1e-4,
  "duration_s": 0.2,
  "trajectory": {"kind": "circle", "duration_s": 0.5, "ramp_in_s": 0.1},
  "controllers": [{"type": "pd"}]
})";

nlohmann::json minimal() { return nlohmann::json::parse(kMinimalScenario); }

// Runs `command` on every shipped .json in scenarios/<folder>, checks the exit code and the
// results' schema, hands each parsed results document to `check`, returns how many ran.
template <typename Check>
int run_every_shipped(CliTest& t, const std::string& folder, const std::string& command, Check check) {
  int count = 0;
  for (const auto& entry : fs::directory_iterator(fs::path(FEEDTUNE_SOURCE_DIR) / "scenarios" / folder)) {
    if (entry.path().extension() != ".json") continue;
    ++count;
    const std::string out = t.path(entry.path().stem().string() + ".json");
    const CommandResult r = run_feedtune(command + " " + entry.path().string() + " -q -o " + out);
    EXPECT_EQ(r.exit_code, 0) << entry.path() << "\n" << r.output;
    if (r.exit_code != 0) continue;
    std::ifstream in(out);
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_EQ(j.at("schema_version"), 1) << entry.path();
    EXPECT_TRUE(j.at("context").contains("git_revision")) << entry.path();
    check(entry.path().string(), j);
  }
  return count;
}

TEST_F(CliTest, EveryShippedScenarioRuns) {
  const int count = run_every_shipped(*this, "", "simulate", [](const std::string& file, const nlohmann::json& j) {
    for (const auto& run : j.at("runs")) {
      EXPECT_EQ(run.at("status"), "completed") << file << " " << run.at("controller");
      EXPECT_TRUE(run.at("metrics").at("axes").at(0).contains("rms_error_um"));
      EXPECT_TRUE(run.at("metrics").at("contour").contains("rms_contour_error_um"));
      EXPECT_TRUE(run.at("metrics").at("axes").at(0).contains("energy_net_j"));
    }
  });
  EXPECT_GE(count, 5);
}

TEST_F(CliTest, EveryShippedStudyRuns) {
  const int count = run_every_shipped(*this, "studies", "batch --jobs 2", [](const std::string&, const nlohmann::json& j) {
    EXPECT_EQ(j.at("complete"), true);
    for (const auto& job : j.at("jobs")) EXPECT_EQ(job.at("status"), "completed") << job.at("labels");
  });
  EXPECT_GE(count, 1);
}

TEST_F(CliTest, EveryShippedGantryScenarioRunsItsTrialsThroughSimulate) {
  const int count = run_every_shipped(*this, "gantry", "simulate", [](const std::string& file, const nlohmann::json& j) {
    EXPECT_EQ(j.at("kind"), "simulate");
    EXPECT_EQ(j.at("scenario").at("plant"), "gantry");
    // As many trials as the scenario asks for (paper 001's learning scenarios: 6; a single
    // run writes no trial list).
    const auto trials = feedtune::testing::read_json(file).value("trials", 1);
    for (const auto& run : j.at("runs")) {
      EXPECT_EQ(run.at("status"), "completed") << file << " " << run.at("controller");
      if (trials > 1) {
        ASSERT_EQ(run.at("trials").size(), static_cast<std::size_t>(trials)) << file;
        for (const auto& t : run.at("trials")) EXPECT_EQ(t.at("status"), "completed");
        // The headline is the last trial.
        EXPECT_EQ(run.at("metrics"), run.at("trials").back().at("metrics"));
      } else {
        EXPECT_FALSE(run.contains("trials")) << file;
      }
      // The carriages are the channels.
      EXPECT_EQ(run.at("metrics").at("axes").at(0).at("axis"), "x1");
      EXPECT_EQ(run.at("metrics").at("axes").at(2).at("axis"), "y");
    }
  });
  EXPECT_GE(count, 2);
  // `trials` is an alias of `simulate`: the same results, kind and default file.
  const std::string scenario = std::string(FEEDTUNE_SOURCE_DIR) + "/scenarios/gantry/paper001_circle.json";
  const CommandResult alias = run_feedtune("trials " + scenario + " -q -o " + path("alias.json"));
  ASSERT_EQ(alias.exit_code, 0) << alias.output;
  EXPECT_EQ(feedtune::testing::read_json(path("alias.json")).at("kind"), "simulate");
}

TEST_F(CliTest, LogWritesCsvTimeSeries) {
  const std::string scenario = write("s.json", kMinimalScenario);
  const CommandResult r = run_feedtune("simulate " + scenario + " -q -o " + path("o.json") +
                                       " --log " + path("log.csv") + " --log-every 10");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream in(path("log.csv"));
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("t,ref_x,pos_x,meas_x,vel_x,force_x,command_x,ref_y,pos_y,meas_y,vel_y,force_y,command_y,contour_error", 0), 0u);
  int rows = 0;
  for (std::string line; std::getline(in, line);) ++rows;
  EXPECT_EQ(rows, 2000 / 10 + 1);
}

struct BadInputCase {
  std::string label;
  std::string document;         // written as the scenario file ("" means: no file)
  std::string expected_field;   // must appear in the message
};

std::vector<BadInputCase> bad_inputs() {
  std::vector<BadInputCase> cases;
  cases.push_back({"missing file", "", "cannot open"});
  cases.push_back({"malformed json", "{\"name\": \"x\", ", "malformed JSON"});
  nlohmann::json j = minimal();
  j["trajectory"]["radius_mm"] = 3;
  cases.push_back({"unknown key", j.dump(), "/trajectory/radius_mm"});
  j = minimal();
  j["sample_time_s"] = "fast";
  cases.push_back({"wrong type", j.dump(), "/sample_time_s"});
  j = minimal();
  j.erase("trajectory");
  cases.push_back({"missing field", j.dump(), "/trajectory"});
  j = minimal();
  j["plant"] = {{"axes", {{{"mass_kg", -1.0}}, {{"mass_kg", 90.0}}}}};
  cases.push_back({"mass <= 0", j.dump(), "/plant/axes/0/mass_kg"});
  j = minimal();
  j["sample_time_s"] = 0.0;
  cases.push_back({"sample time <= 0", j.dump(), "/sample_time_s"});
  j = minimal();
  j["substeps"] = 0;
  cases.push_back({"substeps < 1", j.dump(), "/substeps"});
  j = minimal();
  j["controllers"][0]["gains"] = {{"kp", -5.0}};
  cases.push_back({"gain out of bounds", j.dump(), "/controllers/0/gains/kp"});
  j = minimal();
  j["controllers"][0]["type"] = "lqr";
  cases.push_back({"unknown controller", j.dump(), "/controllers/0/type"});
  j = minimal();
  j["disturbances"] = {{{"kind", "random"}, {"rms_n", 1.0}, {"f_min_hz", 50.0}, {"f_max_hz", 10.0}}};
  cases.push_back({"bad random band", j.dump(), "/disturbances/0/f_max_hz"});
  return cases;
}

TEST_F(CliTest, BadInputGivesClearErrorExitTwoAndNoOutput) {
  for (const BadInputCase& c : bad_inputs()) {
    const std::string scenario = c.document.empty() ? path("does_not_exist.json") : write("bad.json", c.document);
    const std::string out = path("out.json");
    fs::remove(out);
    const CommandResult r = run_feedtune("simulate " + scenario + " -o " + out);
    EXPECT_EQ(r.exit_code, 2) << c.label << "\n" << r.output;
    EXPECT_NE(r.output.find(scenario), std::string::npos) << c.label << ": message names the file\n" << r.output;
    EXPECT_NE(r.output.find(c.expected_field), std::string::npos) << c.label << "\n" << r.output;
    EXPECT_FALSE(fs::exists(out)) << c.label;
  }
}

TEST_F(CliTest, FailedRunLeavesExistingOutputUntouched) {
  const std::string out = write("out.json", "previous results\n");
  nlohmann::json j = minimal();
  j["substeps"] = 0;
  const CommandResult r = run_feedtune("simulate " + write("bad.json", j.dump()) + " -o " + out);
  EXPECT_EQ(r.exit_code, 2);
  std::ifstream in(out);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str(), "previous results\n");
  for (const auto& e : fs::directory_iterator(dir_)) {
    EXPECT_EQ(e.path().string().find(".tmp"), std::string::npos) << "temporary left: " << e.path();
  }
}

// A thread count beyond kMaxThreads is a usage error naming the option, the value and the rule,
// for every command that takes one, before anything runs or is written (100,000 threads
// crashed the process on this machine).
TEST_F(CliTest, AThreadCountAboveTheLimitIsAUsageErrorNamingTheRule) {
  const std::string root = std::string(FEEDTUNE_SOURCE_DIR) + "/scenarios/";
  const std::string out = path("out.json");
  const std::vector<std::string> commands = {
      "batch " + root + "studies/baseline_matrix.json --jobs 100000",
      "tune " + root + "tune/default.json --jobs 100000",
      "identify " + root + "figure_eight.csv --threads 100000",
  };
  for (const std::string& command : commands) {
    fs::remove(out);
    const CommandResult r = run_feedtune(command + " -o " + out);
    EXPECT_EQ(r.exit_code, 2) << command << "\n" << r.output;
    EXPECT_NE(r.output.find("100000"), std::string::npos) << command << "\n" << r.output;
    EXPECT_NE(r.output.find("from 1 to 1024"), std::string::npos) << command << "\n" << r.output;
    EXPECT_FALSE(fs::exists(out)) << command;
  }
}

// "-" (stdout) is for the results JSON only: a log named "-" is refused with one controller
// and with several (whose per-controller names, "-_pd", would otherwise pass as files), with
// or without -o -, and no file is written.
TEST_F(CliTest, ALogNamedDashIsRefusedWhateverTheControllerCount) {
  const std::string several = std::string(FEEDTUNE_SOURCE_DIR) + "/scenarios/circle.json";  // pd, pid
  const std::string single = write("single.json", minimal().dump());                        // pd
  // Run in the scratch folder: a log named "-..." would land in the working folder.
  const std::string in_scratch = "cd '" + dir_.string() + "' && " + FEEDTUNE_BINARY;
  for (const std::string& scenario : {several, single}) {
    for (const std::string& output : {path("out.json"), std::string("-")}) {
      const CommandResult r =
          run_feedtune("simulate " + scenario + " -q --log - -o " + output, in_scratch);
      EXPECT_EQ(r.exit_code, 2) << scenario << " -o " << output << "\n" << r.output;
      EXPECT_NE(r.output.find("--log"), std::string::npos) << r.output;
      EXPECT_NE(r.output.find("only the results JSON (-o -) can go to stdout"), std::string::npos)
          << r.output;
    }
  }
  // The same rule in claim() itself, with the results on stdout too: batch's --csv.
  const std::string study = std::string(FEEDTUNE_SOURCE_DIR) + "/scenarios/studies/baseline_matrix.json";
  const CommandResult csv = run_feedtune("batch " + study + " -q -o - --csv -", in_scratch);
  EXPECT_EQ(csv.exit_code, 2) << csv.output;
  EXPECT_NE(csv.output.find("--csv"), std::string::npos) << csv.output;
  EXPECT_FALSE(fs::exists(path("out.json")));
  for (const auto& e : fs::directory_iterator(dir_)) {
    EXPECT_NE(e.path().filename().string().front(), '-') << "written: " << e.path();
  }
}

TEST_F(CliTest, UsageErrorExitsTwo) {
  EXPECT_EQ(run_feedtune("simulate").exit_code, 2);
  EXPECT_EQ(run_feedtune("no-such-command").exit_code, 2);
  EXPECT_EQ(run_feedtune("--help").exit_code, 0);
}

TEST_F(CliTest, GainsListsBounds) {
  const CommandResult r = run_feedtune("gains pid");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.output.find("ki"), std::string::npos);
  EXPECT_EQ(run_feedtune("gains nonsense").exit_code, 2);
}

TEST_F(CliTest, DivergentRunIsReportedNotCrashed) {
  nlohmann::json j = minimal();
  j["controllers"][0]["gains"] = {{"kp", 1e9}, {"kd", 1e7}};
  j["initial_offset_m"] = {1e-6, 0.0};
  const std::string out = path("o.json");
  const CommandResult r = run_feedtune("simulate " + write("s.json", j.dump()) + " -q -o " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream in(out);
  const nlohmann::json res = nlohmann::json::parse(in);
  EXPECT_NE(res["runs"][0]["status"], "completed");
  EXPECT_FALSE(res["runs"][0]["reason"].get<std::string>().empty());
}

}  // namespace
