// Batch studies and tuning jobs over MPI ranks (distributed/cluster.h), through mpirun and the
// binary: the results equal a single process's; a killed job resumes to the same results;
// SIGINT writes partial results; a job that throws on a worker is a recorded failure and a
// dead worker ends the job without losing finished work. Skipped in builds without MPI.
// Also, without MPI: a job result survives its message encoding bit for bit (WireTest).

#include "cli_support.h"
#include "batch/engine.h"
#include "distributed/wire.h"
#include "io/batch_results.h"
#include "io/study_json.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <vector>

namespace feedtune {
namespace {

namespace fs = std::filesystem;
using feedtune::testing::count_lines;
using feedtune::testing::read_json;
using feedtune::testing::run_feedtune;

const std::string kSource = FEEDTUNE_SOURCE_DIR;

// The results without what depends on time, load or the output's name: the context block and
// every timing field, at any depth.
[[maybe_unused]] nlohmann::json comparable(nlohmann::json j) {  // unused without MPI
  if (j.is_object()) {
    for (const char* key : {"context", "wall_time_s", "evaluations_per_s", "mean_evaluation_s",
                            "points_scenario_file"}) {
      j.erase(key);
    }
    for (auto& [key, value] : j.items()) value = comparable(value);
  } else if (j.is_array()) {
    for (auto& value : j) value = comparable(value);
  }
  return j;
}

TEST(WireTest, AJobResultSurvivesItsMessageBitForBit) {
  // A learning gantry job has trials, signals and every energy term; a study job the rest.
  for (const std::string file : {"scenarios/studies/baseline_matrix.json", "scenarios/studies/gantry_matrix.json"}) {
    const Study study = load_study(kSource + "/" + file);
    for (const std::size_t i : {std::size_t{0}, study.jobs.size() - 1}) {
      const BatchJob& job = study.jobs[i];
      JobResult result = run_job(job);
      result.summary.log.columns = {"t", "x"};  // a log travels too
      result.summary.log.values = {0.0, 1.5, 1e-4, -2.25};
      const JobResult back = wire::decode(wire::encode(result));
      EXPECT_EQ(job_record(job, back).dump(), job_record(job, result).dump()) << file << " job " << i;
      EXPECT_EQ(back.summary.log.values, result.summary.log.values);
      EXPECT_EQ(back.summary.log.columns, result.summary.log.columns);
      EXPECT_EQ(back.trials.size(), result.trials.size());
      EXPECT_EQ(back.summary.wall_time_s, result.summary.wall_time_s);
    }
  }
  JobResult failed;
  failed.index = 7;
  failed.failed = true;
  failed.summary.reason = "it threw";
  const JobResult back = wire::decode(wire::encode(failed));
  EXPECT_TRUE(back.failed);
  EXPECT_EQ(back.index, 7);
  EXPECT_EQ(back.summary.reason, "it threw");
  EXPECT_THROW(wire::decode("\x01\x02"), std::runtime_error);
}

#ifdef FEEDTUNE_MPIEXEC

class MpiTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("feedtune_mpi_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::string write(const std::string& name, const nlohmann::json& j) const {
    std::ofstream(path(name)) << j.dump(2);
    return path(name);
  }
  fs::path dir_;
};

// mpirun's own options: more ranks than the 2 cores CI has, and root in CI's containers.
std::vector<std::string> mpirun_options() {
  std::vector<std::string> o = {FEEDTUNE_MPIEXEC, "--oversubscribe"};
  if (geteuid() == 0) o.push_back("--allow-run-as-root");
  return o;
}

std::string shell_words(const std::vector<std::string>& words) {
  std::string s;
  for (const std::string& w : words) s += (s.empty() ? "'" : " '") + w + "'";
  return s;
}

// Runs `words` (program first) through the shell and waits: exit code and output.
feedtune::testing::CommandResult run_words(const std::vector<std::string>& words) {
  return run_feedtune(shell_words({words.begin() + 1, words.end()}), shell_words({words.front()}));
}

// `mpirun -n ranks feedtune args`, waited for.
feedtune::testing::CommandResult mpirun(int ranks, const std::vector<std::string>& args) {
  std::vector<std::string> words = mpirun_options();
  words.insert(words.end(), {"-n", std::to_string(ranks), FEEDTUNE_BINARY});
  words.insert(words.end(), args.begin(), args.end());
  return run_words(words);
}

// Starts `words` (no shell) in the background, output to `log`; returns its pid.
pid_t start(const std::vector<std::string>& words, const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<std::string> copy = words;
    std::vector<char*> argv;
    for (std::string& w : copy) argv.push_back(w.data());
    argv.push_back(nullptr);
    if (!std::freopen(log.c_str(), "w", stdout) || !std::freopen(log.c_str(), "a", stderr)) _exit(126);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

std::vector<pid_t> children_of(pid_t pid) {
  std::vector<pid_t> children;
  std::ifstream in("/proc/" + std::to_string(pid) + "/task/" + std::to_string(pid) + "/children");
  for (pid_t c; in >> c;) children.push_back(c);
  return children;
}

void wait_for_lines(const std::string& file, int lines) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (count_lines(file) < lines && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

// A study to stop in the middle: the tests signal it once two jobs are in the checkpoint and
// expect it to end before the last. Many jobs, not slow ones, keep that window wide however fast
// the engine gets and however loaded the machine (8 jobs of 0.15 s were once all done before
// mpirun's signal reached the ranks).
constexpr int kSlowStudyJobs = 32;
nlohmann::json slow_study() {
  return {{"name", "slow"},
          {"base", {{"sample_time_s", 5e-5}, {"substeps", 2}, {"sensor", {{"kind", "realistic"}, {"noise_std_m", 1e-7}}}}},
          {"plants", {{{"name", "nominal"}}, {{"name", "heavy"}, {"disturbances", {{{"kind", "parameter_mismatch"}, {"mass", 0.3}}}}}}},
          {"disturbances", {{{"name", "const"}, {"disturbances", {{{"kind", "constant"}, {"force_n", 100.0}}}}},
                            {{"name", "noise"}, {"disturbances", {{{"kind", "random"}, {"rms_n", 10.0}}}}}}},
          {"trajectories", {{{"name", "butterfly"}, {"trajectory", {{"kind", "butterfly"}}}}}},
          {"controllers", {{{"name", "pd"}, {"type", "pd"}}, {{"name", "pid"}, {"type", "pid"}}}},
          {"seeds", {1, 2, 3, 4}}};  // 2 plants x 2 disturbance sets x 2 controllers x 4 seeds
}

TEST_F(MpiTest, AShippedStudyAndATuningJobGiveTheSingleProcessResults) {
  for (const std::string study : {"baseline_matrix.json", "gantry_matrix.json"}) {
    const std::string file = kSource + "/scenarios/studies/" + study;
    ASSERT_EQ(run_feedtune("batch '" + file + "' -q --jobs 2 -o " + path("one_" + study)).exit_code, 0);
    for (const int ranks : {2, 3}) {
      const auto r = mpirun(ranks, {"batch", file, "-q", "--jobs", "1", "-o", path("mpi_" + study)});
      ASSERT_EQ(r.exit_code, 0) << r.output;
      const nlohmann::json mpi = read_json(path("mpi_" + study));
      EXPECT_EQ(mpi["context"]["mpi_ranks"], ranks);
      EXPECT_EQ(comparable(mpi), comparable(read_json(path("one_" + study)))) << study << " on " << ranks << " ranks";
      fs::remove(path("mpi_" + study));
    }
  }
  const std::string job = kSource + "/scenarios/tune/pd_quick.json";
  ASSERT_EQ(run_feedtune("tune '" + job + "' -q --jobs 1 -o " + path("one_tune.json")).exit_code, 0);
  const auto r = mpirun(3, {"tune", job, "-q", "--jobs", "2", "-o", path("mpi_tune.json")});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json mpi = read_json(path("mpi_tune.json"));
  EXPECT_GT(mpi["evaluations"].size(), 10u);
  EXPECT_EQ(comparable(mpi), comparable(read_json(path("one_tune.json"))));
}

TEST_F(MpiTest, AKilledJobResumesToTheSingleProcessResults) {
  const std::string study = write("slow.json", slow_study());
  ASSERT_EQ(run_feedtune("batch " + study + " -q --jobs 2 -o " + path("full.json")).exit_code, 0);
  const std::string out = path("killed.json");
  std::vector<std::string> words = mpirun_options();
  words.insert(words.end(), {"-n", "3", FEEDTUNE_BINARY, "batch", study, "-q", "-o", out});
  const pid_t pid = start(words, path("killed.log"));
  const std::string checkpoint = out + ".checkpoint.jsonl";
  wait_for_lines(checkpoint, 3);
  // The whole MPI job dies at once, as under a scheduler's kill: mpirun and every rank.
  const std::vector<pid_t> ranks = children_of(pid);
  kill(pid, SIGKILL);
  for (const pid_t rank : ranks) kill(rank, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the study finished before it could be killed";
  EXPECT_EQ(ranks.size(), 3u);
  const int finished_before = count_lines(checkpoint) - 1;
  EXPECT_GT(finished_before, 0);
  EXPECT_LT(finished_before, kSlowStudyJobs);
  EXPECT_FALSE(fs::exists(out)) << "no results file before the study ends";
  const auto r = mpirun(3, {"batch", study, "--resume", "-o", out});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("already finished, resumed"), std::string::npos) << r.output;
  EXPECT_EQ(comparable(read_json(out)), comparable(read_json(path("full.json"))));
}

TEST_F(MpiTest, SigintWritesPartialResultsThatResume) {
  const std::string study = write("slow.json", slow_study());
  ASSERT_EQ(run_feedtune("batch " + study + " -q --jobs 2 -o " + path("full.json")).exit_code, 0);
  // A Ctrl-C to mpirun reaches the ranks as SIGTERM (mpirun exits 1, Open MPI's rule); one to
  // rank 0 alone (a scheduler's signal to the first task) makes mpirun exit with rank 0's 130.
  for (const bool to_rank0 : {false, true}) {
    const std::string out = path(to_rank0 ? "rank0.json" : "mpirun.json");
    std::vector<std::string> words = mpirun_options();
    words.insert(words.end(), {"-n", "3", FEEDTUNE_BINARY, "batch", study, "-q", "-o", out});
    const pid_t pid = start(words, out + ".log");
    wait_for_lines(out + ".checkpoint.jsonl", 3);
    const std::vector<pid_t> ranks = children_of(pid);
    ASSERT_EQ(ranks.size(), 3u);
    kill(to_rank0 ? ranks.front() : pid, SIGINT);  // mpirun starts rank 0 first
    int status = 0;
    waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), to_rank0 ? 130 : 1);
    const nlohmann::json partial = read_json(out);
    EXPECT_EQ(partial["complete"], false);
    const int finished = partial["finished_jobs"].get<int>();
    EXPECT_GE(finished, 2);
    EXPECT_LT(finished, kSlowStudyJobs);
    const auto r = mpirun(3, {"batch", study, "-q", "--resume", "-o", out});
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_EQ(comparable(read_json(out)), comparable(read_json(path("full.json"))));
  }
}

TEST_F(MpiTest, AnInterruptedTuningJobResumesToTheSingleProcessFront) {
  nlohmann::json job = read_json(kSource + "/scenarios/tune/pd_quick.json");
  job["budget"]["evaluations"] = 80;  // stopped after 7: a wide window, as for slow_study
  job["scenario_set"]["base"]["sample_time_s"] = 5e-5;  // about 0.1 s per evaluation
  const std::string file = write("slow_tune.json", job);
  ASSERT_EQ(run_feedtune("tune " + file + " -q --jobs 2 -o " + path("full.json")).exit_code, 0);
  const std::string out = path("stopped.json");
  std::vector<std::string> words = mpirun_options();
  words.insert(words.end(), {"-n", "3", FEEDTUNE_BINARY, "tune", file, "-q", "--jobs", "2", "-o", out});
  const pid_t pid = start(words, path("stopped.log"));
  wait_for_lines(out + ".checkpoint.jsonl", 8);
  const std::vector<pid_t> ranks = children_of(pid);
  ASSERT_EQ(ranks.size(), 3u);
  kill(ranks.front(), SIGINT);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 130);
  EXPECT_EQ(read_json(out)["complete"], false);
  const auto r = mpirun(2, {"tune", file, "--resume", "--jobs", "1", "-o", out});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("from the checkpoint"), std::string::npos) << r.output;
  nlohmann::json resumed = comparable(read_json(out)), full = comparable(read_json(path("full.json")));
  resumed.erase("replayed_count");
  full.erase("replayed_count");
  EXPECT_EQ(resumed, full);
}

TEST_F(MpiTest, AWorkerThatReadOtherInputEndsTheJobBeforeAnyResult) {
  const std::string study = write("slow.json", slow_study());
  nlohmann::json other = slow_study();
  other["seeds"] = {2};
  const std::string elsewhere = write("other.json", other);
  std::vector<std::string> words = mpirun_options();
  words.insert(words.end(), {"-n", "1", FEEDTUNE_BINARY, "batch", study, "-q", "-o", path("mpi.json"), ":", "-n",
                             "1", FEEDTUNE_BINARY, "batch", elsewhere, "-q", "-o", path("mpi.json")});
  const auto r = run_words(words);
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("rank 1 read other input than rank 0"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(path("mpi.json")));
}

TEST_F(MpiTest, AJobThatThrowsOnAWorkerIsARecordedFailure) {
  const std::string study = write("slow.json", slow_study());
  ASSERT_EQ(run_feedtune("batch " + study + " -q --jobs 2 -o " + path("full.json")).exit_code, 0);
  std::vector<std::string> words = mpirun_options();
  words.insert(words.end(), {"-n", "1", FEEDTUNE_BINARY, "batch", study, "-q", "-o", path("mpi.json"),
                             ":", "-n", "2", FEEDTUNE_FAULTY_WORKER, "throw", "3", study});
  const auto r = run_words(words);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  nlohmann::json mpi = read_json(path("mpi.json"));
  nlohmann::json full = read_json(path("full.json"));
  ASSERT_EQ(mpi["jobs"].size(), static_cast<std::size_t>(kSlowStudyJobs));
  EXPECT_EQ(mpi["jobs"][3]["status"], "failed");
  EXPECT_EQ(mpi["jobs"][3]["reason"], "injected failure of job 3");
  for (std::size_t i = 0; i < kSlowStudyJobs; ++i) {
    if (i == 3) continue;
    EXPECT_EQ(comparable(mpi["jobs"][i]), comparable(full["jobs"][i])) << "job " << i;
  }
}

TEST_F(MpiTest, ADeadWorkerEndsTheJobAndLosesNoFinishedJob) {
  const std::string study = write("slow.json", slow_study());
  ASSERT_EQ(run_feedtune("batch " + study + " -q --jobs 2 -o " + path("full.json")).exit_code, 0);
  const std::string out = path("mpi.json");
  std::vector<std::string> words = mpirun_options();
  words.insert(words.end(), {"-n", "1", FEEDTUNE_BINARY, "batch", study, "-q", "-o", out, ":", "-n", "2",
                             FEEDTUNE_FAULTY_WORKER, "abort", "5", study});
  const auto died = run_words(words);
  EXPECT_NE(died.exit_code, 0) << died.output;  // mpirun ends the whole job, no hang
  const int finished_before = count_lines(out + ".checkpoint.jsonl") - 1;
  EXPECT_GE(finished_before, 1);
  EXPECT_LT(finished_before, kSlowStudyJobs);
  const auto r = mpirun(2, {"batch", study, "-q", "--resume", "-o", out});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(comparable(read_json(out)), comparable(read_json(path("full.json"))));
}

#else

TEST(MpiTest, SkippedWithoutMpi) {
  GTEST_SKIP() << "built without MPI (CMake FEEDTUNE_MPI; scripts/install-deps.sh --mpi)";
}

#endif

}  // namespace
}  // namespace feedtune
