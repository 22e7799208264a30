// Safe by default, through the binary: no command writes over one of its inputs, an earlier
// result of another command or input, or a checkpoint; names that become paths are checked;
// hostile JSON (deep nesting, numbers out of range, duplicate keys, a directory) is refused
// with exit 2 and a message naming the file, the place and the rule. Every refusal leaves
// every pre-existing file byte-identical.

#include "cli_support.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

namespace {

namespace fs = std::filesystem;

using feedtune::testing::CommandResult;
using feedtune::testing::run_feedtune;

constexpr int kExitInputError = 2;

// A short scenario: each run costs milliseconds.
const char* kScenario = R"({
  "name": "tiny",
  "sample_time_s": 1e-4,
  "duration_s": 0.05,
  "trajectory": {"kind": "circle", "duration_s": 0.5, "ramp_in_s": 0.1},
  "controllers": [{"type": "pd"}]
})";

const char* kStudy = R"({
  "name": "tiny_study",
  "base": {"sample_time_s": 1e-4, "duration_s": 0.05,
           "trajectory": {"kind": "circle", "duration_s": 0.5, "ramp_in_s": 0.1}},
  "controllers": [{"name": "pd", "type": "pd"}],
  "seeds": [1, 2]
})";

const char* kTuneJob = R"({
  "name": "tiny_job",
  "controller": {"type": "pd"},
  "free_gains": [{"name": "kp", "lower": 1e5, "upper": 1e8}, {"name": "kd", "lower": 1e2, "upper": 1e5}],
  "scenario_set": {"base": {"sample_time_s": 1e-4, "duration_s": 0.05,
                            "trajectory": {"kind": "circle", "duration_s": 0.5, "ramp_in_s": 0.1}}},
  "budget": {"evaluations": 4},
  "search": {"algorithm": "random", "front_points": 2},
  "seed": 1
})";

using feedtune::testing::stdout_of;

std::string slurp(const fs::path& p) { return feedtune::testing::file_bytes(p); }

class OutputSafetyTest : public feedtune::testing::ScratchDirTest {
 protected:
  OutputSafetyTest() : ScratchDirTest("feedtune_safety_") {}

  /// Runs feedtune in the scratch folder (so default names land in its results/).
  CommandResult here(const std::string& args) {
    return run_feedtune(args, "cd " + dir_.string() + " && " + std::string(FEEDTUNE_BINARY));
  }

  /// Every regular file below the scratch folder with its bytes.
  std::map<std::string, std::string> snapshot() const { return feedtune::testing::snapshot(dir_); }

  /// Expects a refusal: exit 2, a message holding every `needle`, and nothing changed.
  void expect_refused(const std::string& args, const std::vector<std::string>& needles) {
    const auto before = snapshot();
    const CommandResult r = here(args);
    EXPECT_EQ(r.exit_code, kExitInputError) << args << "\n" << r.output;
    for (const std::string& n : needles)
      EXPECT_NE(r.output.find(n), std::string::npos) << args << ": no '" << n << "' in\n"
                                                     << r.output;
    EXPECT_EQ(snapshot(), before) << args << ": a file was created, changed or removed";
  }
};

TEST_F(OutputSafetyTest, NoCommandWritesOverItsInput) {
  write("s.json", kScenario);
  write("study.json", kStudy);
  write("job.json", kTuneJob);
  expect_refused("simulate s.json -q -o s.json", {"s.json", "-o", "is an input"});
  expect_refused("simulate s.json -q -o ./s.json", {"-o", "is an input"});
  expect_refused("simulate s.json -q --log s.json", {"--log", "is an input"});
  expect_refused("batch study.json -q -o study.json", {"-o", "is an input"});
  expect_refused("batch study.json -q --csv study.json", {"--csv", "is an input"});
  expect_refused("tune job.json -q -o job.json", {"-o", "is an input"});
  // The points scenario beside the results: -o x.json writes x_points.json.
  write("out_points.json", kScenario);
  expect_refused("tune job.json -q -o out.json", {"out_points.json", "--force"});
  // Through a symbolic link and a hard link, the input is still recognised.
  fs::create_symlink(dir_ / "s.json", dir_ / "alias.json");
  fs::create_hard_link(dir_ / "s.json", dir_ / "hard.json");
  expect_refused("simulate s.json -q -o alias.json", {"is an input"});
  expect_refused("simulate s.json -q -o hard.json", {"is an input"});
  // Two outputs of one command on one file.
  expect_refused("batch study.json -q -o r.json --csv r.json", {"two outputs"});
}

TEST_F(OutputSafetyTest, ReplacesOnlyWhatTheSameCommandWroteFromTheSameInput) {
  write("s.json", kScenario);
  write("foreign.json", "{\"mine\": true}\n");
  expect_refused("simulate s.json -q -o foreign.json",
                 {"foreign.json", "--force", "feedtune simulate"});
  // The same command from the same input replaces its own results; a rerun works.
  ASSERT_EQ(here("simulate s.json -q -o r.json").exit_code, 0);
  ASSERT_EQ(here("simulate s.json -q -o r.json").exit_code, 0);
  // Another input of the same name, or another command, may not replace them.
  write("t.json", kScenario);
  expect_refused("simulate t.json -q -o r.json", {"r.json", "--force"});
  write("study.json", kStudy);
  expect_refused("batch study.json -q -o r.json", {"r.json", "feedtune batch", "--force"});
  // --force replaces a foreign file (never an input).
  const CommandResult forced = here("simulate s.json -q -o foreign.json --force");
  ASSERT_EQ(forced.exit_code, 0) << forced.output;
  EXPECT_EQ(feedtune::testing::read_json(path("foreign.json")).at("kind"), "simulate");
  expect_refused("simulate s.json -q -o s.json --force", {"is an input"});
  // A log written by the same command from the same input is replaced with its results.
  ASSERT_EQ(here("simulate s.json -q -o logged.json --log run.csv").exit_code, 0);
  ASSERT_EQ(here("simulate s.json -q -o logged.json --log run.csv").exit_code, 0);
  // ... but not a foreign file of that name.
  write("foreign.csv", "a,b\n1,2\n");
  expect_refused("simulate s.json -q -o logged.json --log foreign.csv",
                 {"foreign.csv", "--log", "--force"});
}

TEST_F(OutputSafetyTest, DefaultNamesCarryTheCommand) {
  fs::create_directories(dir_ / "scenarios");
  write("scenarios/tiny.json", kScenario);
  nlohmann::json job = nlohmann::json::parse(kTuneJob);
  job["name"] = "tiny";  // the same name as the scenario: the default names must still differ
  write("scenarios/tiny_job.json", job);
  ASSERT_EQ(here("simulate scenarios/tiny.json -q").exit_code, 0);
  const std::string simulated = slurp(dir_ / "results" / "tiny_simulate.json");
  const CommandResult tuned = here("tune scenarios/tiny_job.json -q");
  ASSERT_EQ(tuned.exit_code, 0) << tuned.output;
  EXPECT_TRUE(fs::exists(dir_ / "results" / "tiny_tune.json"));
  EXPECT_TRUE(fs::exists(dir_ / "results" / "tiny_tune_points.json"));
  EXPECT_EQ(slurp(dir_ / "results" / "tiny_simulate.json"), simulated);
  // Simulating the chosen points writes beside them, never over them.
  const std::string points = slurp(dir_ / "results" / "tiny_tune_points.json");
  const CommandResult again = here("simulate results/tiny_tune_points.json -q");
  ASSERT_EQ(again.exit_code, 0) << again.output;
  ASSERT_EQ(here("simulate results/tiny_tune_points.json -q").exit_code, 0);
  EXPECT_EQ(slurp(dir_ / "results" / "tiny_tune_points.json"), points);
  EXPECT_EQ(slurp(dir_ / "results" / "tiny_simulate.json"), simulated);
}

TEST_F(OutputSafetyTest, TheReadmeOrderLeavesEveryEarlierResultIntact) {
  // The README's commands in order, in a scratch copy of the shipped scenarios (shortened by
  // --evaluations where a command takes a budget).
  fs::copy(fs::path(FEEDTUNE_SOURCE_DIR) / "scenarios", dir_ / "scenarios",
           fs::copy_options::recursive);
  const std::vector<std::string> commands = {
      "simulate scenarios/default.json -q",
      "tune scenarios/tune/pd_quick.json -q --evaluations 4 --jobs 2",
      "simulate results/pd_quick_tune_points.json -q",
      "simulate scenarios/circle.json -q --log results/circle.csv",
      "tune scenarios/tune/pd_quick.json -q --evaluations 4",
  };
  std::map<std::string, std::string> before;
  for (const std::string& c : commands) {
    const CommandResult r = here(c);
    ASSERT_EQ(r.exit_code, 0) << c << "\n" << r.output;
    const auto after = snapshot();
    for (const auto& [file, bytes] : before) {
      ASSERT_TRUE(after.count(file)) << c << " removed " << file;
      // Only a rerun of the same command on the same input may replace its own files.
      const bool own = c.rfind("tune scenarios/tune/pd_quick.json", 0) == 0 &&
                       file.rfind("results/pd_quick_tune", 0) == 0;
      if (!own) {
        EXPECT_EQ(after.at(file), bytes) << c << " changed " << file;
      }
    }
    before = after;
  }
}

TEST_F(OutputSafetyTest, ResultsToStdoutAndThroughSymlinks) {
  write("s.json", kScenario);
  // -o -: the JSON alone on stdout (the summary goes to stderr), no file named "-".
  const std::string cd =
      "cd " + dir_.string() + " && " + std::string(FEEDTUNE_BINARY) + " simulate s.json -o - ";
  const std::string json = stdout_of(cd + "2>/dev/null");
  const nlohmann::json j = nlohmann::json::parse(json);  // nothing but the JSON on stdout
  EXPECT_EQ(j.at("kind"), "simulate");
  EXPECT_FALSE(fs::exists(dir_ / "-"));
  const std::string summary = stdout_of(cd + "2>&1 >/dev/null");
  EXPECT_NE(summary.find("rms contour"), std::string::npos) << summary;
  // A symbolic link is kept; its target gets the results.
  fs::create_directories(dir_ / "store");
  fs::create_symlink("store/target.json", dir_ / "link.json");
  ASSERT_EQ(here("simulate s.json -q -o link.json").exit_code, 0);
  ASSERT_EQ(here("simulate s.json -q -o link.json").exit_code, 0);
  EXPECT_TRUE(fs::is_symlink(dir_ / "link.json"));
  EXPECT_EQ(feedtune::testing::read_json(path("store/target.json")).at("kind"), "simulate");
  // A directory is never an output.
  fs::create_directories(dir_ / "adir");
  expect_refused("simulate s.json -q -o adir", {"adir", "directory"});
}

TEST_F(OutputSafetyTest, ACheckpointIsNeverDiscardedSilently) {
  write("study.json", kStudy);
  write("job.json", kTuneJob);
  write("b.json.checkpoint.jsonl", "{\"feedtune_checkpoint\": 1}\n");
  write("t.json.checkpoint.jsonl", "{\"feedtune_checkpoint\": 1}\n");
  expect_refused("batch study.json -q -o b.json",
                 {"b.json.checkpoint.jsonl", "--resume", "--restart"});
  expect_refused("tune job.json -q -o t.json",
                 {"t.json.checkpoint.jsonl", "--resume", "--restart"});
  expect_refused("tune job.json -q -o t.json --resume --restart", {"--restart"});
  // --restart is the explicit way to start over.
  const CommandResult restarted = here("batch study.json -q -o b.json --restart");
  EXPECT_EQ(restarted.exit_code, 0) << restarted.output;
  EXPECT_TRUE(fs::exists(dir_ / "b.json"));
}

// --resume on a checkpoint damaged from outside (not by a kill, which tears only the last line)
// is refused naming the line, the file untouched: neither starting afresh nor reading on past
// the damage may drop the records it holds. Only a torn header alone starts afresh.
TEST_F(OutputSafetyTest, ADamagedCheckpointIsRefusedOnResumeNamingTheLine) {
  write("job.json", kTuneJob);
  const std::string checkpoint = "t.json.checkpoint.jsonl";
  write(checkpoint, std::string(1, '\0') + "\xff garbage\n{\"run\": 0}\n");
  expect_refused("tune job.json -q -o t.json --resume",
                 {checkpoint, "line 1", "not a feedtune checkpoint", "--restart"});
  write(checkpoint, "[1, 2]\n");
  expect_refused("tune job.json -q -o t.json --resume",
                 {checkpoint, "line 1", "no job_fingerprint", "--restart"});
  // The job's own header: the fingerprint a mismatching header's refusal names.
  write(checkpoint, "{\"feedtune_checkpoint\": 1, \"job_fingerprint\": \"0000\"}\n");
  const CommandResult mismatch = here("tune job.json -q -o t.json --resume");
  const std::size_t open = mismatch.output.find("input (");
  ASSERT_NE(open, std::string::npos) << mismatch.output;
  const std::size_t close = mismatch.output.find(')', open);
  const std::string fingerprint = mismatch.output.substr(open + 7, close - open - 7);
  const std::string header =
      nlohmann::json{{"feedtune_checkpoint", 1}, {"job_fingerprint", fingerprint}}.dump() + "\n";
  write(checkpoint, header + "{\"run\": 0, \"ind\n{\"run\": 0}\n");
  expect_refused("tune job.json -q -o t.json --resume",
                 {checkpoint, "line 2", "not JSON", "--restart"});
  // A header torn by a kill (no newline) is no record: the run starts afresh and completes.
  write(checkpoint, header.substr(0, 10));
  const CommandResult fresh = here("tune job.json -q -o t.json --resume");
  EXPECT_EQ(fresh.exit_code, 0) << fresh.output;
  EXPECT_TRUE(fs::exists(dir_ / "t.json"));
}

TEST_F(OutputSafetyTest, NamesThatBecomePathsAreChecked) {
  for (const std::string name : {"../../escaped", "a/b", ".hidden", "tab\there"}) {
    nlohmann::json s = nlohmann::json::parse(kScenario);
    s["name"] = name;
    write("s.json", s);
    expect_refused("simulate s.json -q", {"s.json", "/name", "file name"});
    nlohmann::json c = nlohmann::json::parse(kScenario);
    c["controllers"][0]["name"] = name;
    write("c.json", c);
    expect_refused("simulate c.json -q --log run.csv",
                   {"c.json", "/controllers/0/name", "file name"});
    nlohmann::json st = nlohmann::json::parse(kStudy);
    st["name"] = name;
    write("st.json", st);
    expect_refused("batch st.json -q", {"st.json", "/name"});
    nlohmann::json j = nlohmann::json::parse(kTuneJob);
    j["name"] = name;
    write("j.json", j);
    expect_refused("tune j.json -q", {"j.json", "/name"});
  }
  EXPECT_FALSE(fs::exists(dir_.parent_path().parent_path() / "escaped_simulate.json"));
}

TEST_F(OutputSafetyTest, HostileJsonIsRefusedByEveryReader) {
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  write("deep.json", deep);
  for (const std::string command : {"simulate", "batch", "tune", "trials"}) {
    expect_refused(command + " deep.json -q", {"deep.json", "nested deeper than 64"});
  }
  // A number beyond a double's range, with its line and column.
  write("big.json", "{\n  \"name\": \"x\",\n  \"sample_time_s\": 1e400\n}\n");
  expect_refused("simulate big.json -q", {"big.json", "line 3, column", "1e400", "out of range"});
  write("bigint.json", "{\"name\": \"x\", \"seed\": 1" + std::string(400, '0') + "}");
  expect_refused("simulate bigint.json -q", {"bigint.json", "out of range"});
  // A key given twice, named by its JSON pointer.
  write("dup.json", R"({"name": "x", "trajectory": {"kind": "circle", "kind": "heart"}})");
  expect_refused("simulate dup.json -q", {"dup.json", "/trajectory/kind", "twice"});
  // A long malformed value is quoted capped.
  write("long.json", "{\"name\": \"" + std::string(1 << 20, 'a'));
  const CommandResult r = here("simulate long.json -q");
  EXPECT_EQ(r.exit_code, kExitInputError);
  EXPECT_LT(r.output.size(), 1000u) << "the message quotes an unbounded value";
  // An integer beyond the range a count can hold does not wrap.
  nlohmann::json s = nlohmann::json::parse(kScenario);
  s["substeps"] = 4294967297LL;
  write("wrap.json", s);
  expect_refused("simulate wrap.json -q", {"wrap.json", "/substeps", "4294967297"});
  // A trajectory's own consistency rule (a ramp longer than the circle) names the file.
  nlohmann::json ramp = nlohmann::json::parse(kScenario);
  ramp["trajectory"]["ramp_in_s"] = 5.0;
  write("ramp.json", ramp);
  expect_refused("simulate ramp.json -q", {"ramp.json", "/trajectory", "ramp_in_s"});
  // A folder or a missing file as input.
  fs::create_directories(dir_ / "folder.json");
  for (const std::string command : {"simulate", "batch", "tune", "trials"}) {
    expect_refused(command + " folder.json -q", {"folder.json", "directory"});
    expect_refused(command + " missing.json -q", {"missing.json"});
  }
}

TEST_F(OutputSafetyTest, AmbiguousStudiesAndJobsAreRefused) {
  nlohmann::json st = nlohmann::json::parse(kStudy);
  st["seeds"] = {1, 2, 1};
  write("seeds.json", st);
  expect_refused("batch seeds.json -q", {"seeds.json", "/seeds/2", "unique"});
  st = nlohmann::json::parse(kStudy);
  st["exclude"] = {{{"controllers", "pdd"}}};
  write("exclude.json", st);
  expect_refused("batch exclude.json -q",
                 {"exclude.json", "/exclude/0/controllers", "pdd", "names no entry"});
  st = nlohmann::json::parse(kStudy);
  st["factors"] = 1;
  write("unknown.json", st);
  // The unknown-key message lists every key a study takes, not only those it met.
  expect_refused("batch unknown.json -q",
                 {"unknown.json", "/factors", "trajectories", "sensors", "pair", "exclude"});
  nlohmann::json job = nlohmann::json::parse(kTuneJob);
  job["objectives"] = {{{"metric", "energy_net_j"}, {"aggregate", "mean"}},
                       {{"metric", "energy_net_j"}, {"aggregate", "mean"}}};
  write("twice.json", job);
  expect_refused("tune twice.json -q", {"twice.json", "/objectives/1", "same objective twice"});
}

TEST_F(OutputSafetyTest, CliConventions) {
  const CommandResult version = run_feedtune("--version");
  EXPECT_EQ(version.exit_code, 0);
  EXPECT_NE(version.output.find("feedtune 0."), std::string::npos) << version.output;
  EXPECT_NE(version.output.find("git "), std::string::npos) << version.output;
  // Every controller type of either machine lists its gains.
  for (const std::string type :
       {"pd", "pid", "so_rtsm", "artsm", "gismc", "modified_adaptive_smc", "smc_learning"}) {
    const CommandResult g = run_feedtune("gains " + type);
    EXPECT_EQ(g.exit_code, 0) << type << "\n" << g.output;
  }
  const CommandResult unknown = run_feedtune("gains nope");
  EXPECT_EQ(unknown.exit_code, kExitInputError);
  EXPECT_NE(unknown.output.find("gismc"), std::string::npos) << unknown.output;
  // A range message a person can read (it once printed a 300-digit bound).
  write("study.json", kStudy);
  const CommandResult jobs = run_feedtune("batch " + path("study.json") + " --jobs 0");
  EXPECT_EQ(jobs.exit_code, kExitInputError);
  EXPECT_NE(jobs.output.find("--jobs"), std::string::npos) << jobs.output;
  EXPECT_LT(jobs.output.size(), 200u) << jobs.output;
  // Help shows defaults.
  const CommandResult help = run_feedtune("batch --help");
  EXPECT_NE(help.output.find("--jobs INT=1"), std::string::npos) << help.output;
}

}  // namespace
