// Batch engine: study expansion, thread-count independence, early abort, resume after
// SIGKILL and SIGINT, CSV, and rerunning one job alone.

#include "cli_support.h"
#include "core/input_error.h"
#include "io/study_json.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

namespace feedtune {
namespace {

namespace fs = std::filesystem;

class BatchTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("feedtune_batch_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const nlohmann::json& j) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << j.dump(2);
    return p.string();
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

// Runs feedtune with arguments, waits, returns the exit code; output goes to a log file.
int run(const std::vector<std::string>& args, const std::string& log = "/dev/null") {
  std::string command = FEEDTUNE_BINARY;
  for (const std::string& a : args) command += " '" + a + "'";
  command += " > '" + log + "' 2>&1";
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

using feedtune::testing::count_lines;
using feedtune::testing::start_feedtune;
nlohmann::json read(const std::string& file) { return feedtune::testing::read_json(file); }

// The results without the fields that depend on time or load.
std::string comparable(nlohmann::json j) {
  j.erase("context");
  for (auto& r : j["jobs"]) {
    if (!r.is_null()) r.erase("wall_time_s");
  }
  return j.dump();
}

nlohmann::json small_study() {
  return {{"name", "small"},
          {"base", {{"sample_time_s", 1e-4}, {"sensor", {{"kind", "realistic"}, {"noise_std_m", 1e-7}}}}},
          {"plants", {{{"name", "nominal"}}, {{"name", "heavy"}, {"disturbances", {{{"kind", "parameter_mismatch"}, {"mass", 0.3}}}}}}},
          {"disturbances", {{{"name", "const"}, {"disturbances", {{{"kind", "constant"}, {"force_n", 100.0}}}}},
                            {{"name", "noise"}, {"disturbances", {{{"kind", "random"}, {"rms_n", 10.0}}}}}}},
          {"trajectories", {{{"name", "circle"}, {"trajectory", {{"kind", "circle"}, {"duration_s", 0.5}, {"ramp_in_s", 0.2}}}},
                            {{"name", "heart"}, {"trajectory", {{"kind", "heart"}, {"duration_s", 0.5}}}}}},
          {"controllers", {{{"name", "pd"}, {"type", "pd"}}, {{"name", "pid"}, {"type", "pid"}}}},
          {"seeds", {1, 2}}};
}

// Jobs long enough (about 0.3 s each) to interrupt one in the middle of a study.
nlohmann::json slow_study() {
  nlohmann::json s = small_study();
  s["name"] = "slow";
  s["trajectories"] = {{{"name", "butterfly"}, {"trajectory", {{"kind", "butterfly"}}}}};
  s["base"]["sample_time_s"] = 5e-5;
  s["base"]["substeps"] = 2;
  s["seeds"] = {1};  // 16 jobs
  return s;
}

TEST_F(BatchTest, ExpandsCrossPairAndExclude) {
  const Study crossed = load_study(write("a.json", small_study()));
  EXPECT_EQ(crossed.jobs.size(), 2u * 2 * 2 * 2 * 2);
  EXPECT_EQ(crossed.jobs[0].labels.front(), (std::pair<std::string, std::string>{"plants", "nominal"}));
  // The last factor varies fastest.
  EXPECT_EQ(crossed.jobs[1].labels.back().second, "2");

  nlohmann::json paired = small_study();
  paired["pair"] = {"plants", "disturbances"};
  const Study p = load_study(write("b.json", paired));
  ASSERT_EQ(p.jobs.size(), 2u * 2 * 2 * 2);
  for (const BatchJob& job : p.jobs) {
    const bool nominal = job.labels[0].second == "nominal";
    EXPECT_EQ(job.labels[1].second, nominal ? "const" : "noise");
  }

  nlohmann::json excluded = small_study();
  excluded["exclude"] = {{{"controllers", "pd"}, {"trajectories", "heart"}}};
  EXPECT_EQ(load_study(write("c.json", excluded)).jobs.size(), 32u - 8u);
}

TEST_F(BatchTest, BadStudiesAreRejectedBeforeAnythingRuns) {
  nlohmann::json unequal = small_study();
  unequal["pair"] = {"plants", "seeds"};
  unequal["seeds"] = {1, 2, 3};
  EXPECT_THROW(load_study(write("a.json", unequal)), InputError);

  nlohmann::json typo = small_study();
  typo["seed"] = {1};
  try {
    load_study(write("b.json", typo));
    ADD_FAILURE() << "unknown key accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "/seed");
  }

  nlohmann::json bad_job = small_study();
  bad_job["plants"][1]["disturbances"][0]["mass"] = -2.0;
  try {
    load_study(write("c.json", bad_job));
    ADD_FAILURE() << "non-physical plant accepted";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("plants=heavy"), std::string::npos) << what;
    EXPECT_NE(what.find("/disturbances/0/mass"), std::string::npos) << what;
  }
  EXPECT_EQ(run({"batch", path("c.json"), "-o", path("out.json")}), 2);
  EXPECT_FALSE(fs::exists(path("out.json")));
}

TEST_F(BatchTest, ResultsDoNotDependOnThreadCount) {
  const std::string study = write("s.json", small_study());
  ASSERT_EQ(run({"batch", study, "-q", "--jobs", "1", "-o", path("one.json")}), 0);
  ASSERT_EQ(run({"batch", study, "-q", "--jobs", "2", "-o", path("two.json")}), 0);
  const nlohmann::json one = read(path("one.json"));
  EXPECT_EQ(one["schema_version"], 1);
  EXPECT_EQ(one["complete"], true);
  EXPECT_EQ(one["jobs"].size(), 32u);
  EXPECT_EQ(one["groups"].size(), 8u);  // disturbances x trajectories x controllers
  EXPECT_EQ(comparable(one), comparable(read(path("two.json"))));
  EXPECT_FALSE(fs::exists(path("one.json.checkpoint.jsonl"))) << "checkpoint removed when complete";
}

TEST_F(BatchTest, GroupStatisticsSummariseSeedsAndPlants) {
  ASSERT_EQ(run({"batch", write("s.json", small_study()), "-q", "-o", path("r.json")}), 0);
  const nlohmann::json r = read(path("r.json"));
  const nlohmann::json& g = r["groups"][0];
  EXPECT_EQ(g["jobs"], 4);  // 2 plants x 2 seeds
  std::vector<double> values;
  for (const auto& job : r["jobs"]) {
    bool member = true;
    for (auto it = g["labels"].begin(); it != g["labels"].end(); ++it) {
      member = member && job["labels"][it.key()] == *it;
    }
    if (member) values.push_back(job["metrics"]["contour"]["rms_contour_error_um"].get<double>());
  }
  ASSERT_EQ(values.size(), 4u);
  double sum = 0.0, worst = 0.0;
  for (double v : values) {
    sum += v;
    worst = std::max(worst, v);
  }
  EXPECT_DOUBLE_EQ(g["stats"]["rms_contour_error_um"]["mean"].get<double>(), sum / 4.0);
  EXPECT_DOUBLE_EQ(g["stats"]["rms_contour_error_um"]["worst"].get<double>(), worst);
  std::sort(values.begin(), values.end());
  // 90th percentile, linear interpolation between the 3rd and 4th of 4 sorted values.
  EXPECT_NEAR(g["stats"]["rms_contour_error_um"]["p90"].get<double>(), values[2] + 0.7 * (values[3] - values[2]), 1e-9);
}

TEST_F(BatchTest, EarlyAbortIsRecordedWithReasonAndTime) {
  nlohmann::json s = small_study();
  s["base"]["abort"] = {{"max_contour_error_m", 20e-6}};
  ASSERT_EQ(run({"batch", write("s.json", s), "-q", "-o", path("r.json"), "--csv", path("r.csv")}), 0);
  const nlohmann::json r = read(path("r.json"));
  int aborted = 0;
  for (const auto& job : r["jobs"]) {
    if (job["status"] == "out_of_bounds") {
      ++aborted;
      EXPECT_NE(job["reason"].get<std::string>().find("contour error"), std::string::npos);
      EXPECT_LT(job["end_time_s"].get<double>(), 0.5);
    }
  }
  EXPECT_GT(aborted, 0);  // PD's 100 N / kp = 25 um offset crosses 20 um
  EXPECT_LT(aborted, 32);
  EXPECT_EQ(count_lines(path("r.csv")), 33);
}

TEST_F(BatchTest, OneJobRerunsAloneWithSimulate) {
  ASSERT_EQ(run({"batch", write("s.json", small_study()), "-q", "-o", path("r.json")}), 0);
  const nlohmann::json job = read(path("r.json"))["jobs"][5];
  ASSERT_EQ(run({"simulate", write("job.json", job["scenario"]), "-q", "-o", path("alone.json")}), 0);
  const nlohmann::json alone = read(path("alone.json"))["runs"][0];
  EXPECT_EQ(alone["metrics"].dump(), job["metrics"].dump());
}

TEST_F(BatchTest, ResumeAfterSigkillEqualsUninterruptedRun) {
  const std::string study = write("slow.json", slow_study());
  ASSERT_EQ(run({"batch", study, "-q", "--jobs", "2", "-o", path("full.json")}), 0);
  const std::string out = path("killed.json");
  const pid_t pid = start_feedtune({"batch", study, "-q", "--jobs", "2", "-o", out});
  const std::string checkpoint = out + ".checkpoint.jsonl";
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (count_lines(checkpoint) < 4 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the study finished before it could be killed";
  const int finished_before = count_lines(checkpoint) - 1;
  EXPECT_GT(finished_before, 0);
  EXPECT_LT(finished_before, 16);
  EXPECT_FALSE(fs::exists(out)) << "no results file before the study ends";
  ASSERT_EQ(run({"batch", study, "--resume", "--jobs", "2", "-o", out}, path("resume.log")), 0);
  std::ifstream log(path("resume.log"));
  std::stringstream text;
  text << log.rdbuf();
  EXPECT_NE(text.str().find("already finished, resumed"), std::string::npos) << text.str();
  EXPECT_EQ(comparable(read(out)), comparable(read(path("full.json"))));
}

TEST_F(BatchTest, SigintWritesFinishedJobsAndResumes) {
  const std::string study = write("slow.json", slow_study());
  const std::string out = path("interrupted.json");
  const pid_t pid = start_feedtune({"batch", study, "-q", "--jobs", "1", "-o", out});
  const std::string checkpoint = out + ".checkpoint.jsonl";
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (count_lines(checkpoint) < 3 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid, SIGINT);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 130);
  const nlohmann::json partial = read(out);
  EXPECT_EQ(partial["complete"], false);
  const int finished = partial["finished_jobs"].get<int>();
  EXPECT_GE(finished, 2);
  EXPECT_LT(finished, 16);
  int non_null = 0;
  for (const auto& j : partial["jobs"]) non_null += j.is_null() ? 0 : 1;
  EXPECT_EQ(non_null, finished);
  ASSERT_EQ(run({"batch", study, "-q", "--resume", "-o", out}), 0);
  ASSERT_EQ(run({"batch", study, "-q", "-o", path("full.json")}), 0);
  EXPECT_EQ(comparable(read(out)), comparable(read(path("full.json"))));
}

TEST_F(BatchTest, ForeignCheckpointIsRefused) {
  const std::string a = write("a.json", small_study());
  nlohmann::json other = small_study();
  other["seeds"] = {7};
  const std::string out = path("r.json");
  std::ofstream(out + ".checkpoint.jsonl") << nlohmann::json{{"feedtune_checkpoint", 1}, {"study_fingerprint", "0000"}}.dump() << "\n";
  EXPECT_EQ(run({"batch", a, "-q", "--resume", "-o", out}), 2);
}

}  // namespace
}  // namespace feedtune
