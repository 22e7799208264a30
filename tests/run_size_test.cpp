// Sizes are checked before work starts: 64-bit sample counts, the sample time, sample count,
// integration steps and memory bounds (refused with the field, the estimate and the bound, and
// nothing written, by simulate, batch, tune and trials alike); progress lines and Ctrl-C on
// long simulate and trials runs.

#include "sim/run_size.h"
#include "cli_support.h"
#include "sim/simulator.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <csignal>
#include <map>
#include <thread>

namespace feedtune {
namespace {

using testing::run_feedtune;

// ---- the count function ----

TEST(RunSize, SampleCountIsExactPastThirtyTwoBits) {
  // 2^31 + 1 samples at 10 kHz, and the issue's 429,496.8 s (4,294,968,000 samples: past 2^32,
  // where a 32-bit count wrapped to 704 samples and the run "completed" after 0.07 s).
  EXPECT_EQ(sample_count(214748.3649, 1e-4), std::int64_t{2147483649});
  EXPECT_EQ(sample_count(429496.8, 1e-4), std::int64_t{4294968000});
  EXPECT_EQ(sample_count(2.0, 1e-4), 20000);
  EXPECT_EQ(sample_count(0.0, 1e-4), 0);
}

TEST(RunSize, SampleCountSaturatesAboveTheBound) {
  for (const double duration : {1e7, 1e300, std::numeric_limits<double>::infinity()}) {
    EXPECT_EQ(sample_count(duration, 1e-4), kMaxSamples + 1) << duration;
  }
  EXPECT_EQ(sample_count(2.0, 1e-12), kMaxSamples + 1);
  EXPECT_EQ(sample_count(std::numeric_limits<double>::quiet_NaN(), 1e-4), kMaxSamples + 1);
  EXPECT_EQ(sample_count(-1.0, 1e-4), 0);
}

TEST(RunSize, FootprintCountsEveryPerSampleBuffer) {
  const TrajectoryPtr path = testing::butterfly();
  SimulationOptions o;
  o.duration_s = 1.0;
  // 1e4 samples + 1 instants x (e and force of 2 axes, the time, contour error) x 8 bytes.
  EXPECT_DOUBLE_EQ(run_footprint(o, *path, 2, 3).metrics_bytes, 10001.0 * 6 * 8);
  EXPECT_DOUBLE_EQ(run_footprint(o, *path, 2, 3).log_bytes(), 0.0);
  o.metrics.contour = false;
  EXPECT_DOUBLE_EQ(run_footprint(o, *path, 2, 3).metrics_bytes, 10001.0 * 5 * 8);
  // A circle adds the ballbar's radial deviation.
  EXPECT_DOUBLE_EQ(run_footprint(o, *make_circle(CircleOptions{}), 2, 3).metrics_bytes,
                   10001.0 * 6 * 8);
  o.log_every = 10;
  const RunFootprint f = run_footprint(o, *path, 2, 3);
  EXPECT_DOUBLE_EQ(f.log_rows, 1002.0);
  EXPECT_DOUBLE_EQ(f.log_columns, 2.0 + 2 * (6 + 3));
}

TEST(RunSize, ValidateRefusesEachSizeRule) {
  const FeedDrive drive = paper000_feed_drive();
  const TrajectoryPtr path = testing::butterfly();
  SimulationOptions o;
  o.sample_time_s = 1e-10;
  const auto c = testing::controller("pd", drive, o.sample_time_s);
  EXPECT_NE(validate(o, drive, *c, *path).find("must be >= 1e-09 s"), std::string::npos);
  o.sample_time_s = 1e-4;
  const auto c4 = testing::controller("pd", drive, o.sample_time_s);
  o.duration_s = 1e7;
  EXPECT_NE(validate(o, drive, *c4, *path).find("exceed the bound of 1e+10 samples"),
            std::string::npos);
  o.duration_s = 1e5;
  o.substeps = 1000;
  EXPECT_NE(validate(o, drive, *c4, *path).find("exceed the bound of 1e+11 steps"),
            std::string::npos);
  o.substeps = 4;
  EXPECT_NE(validate(o, drive, *c4, *path).find("more than the bound of 2 GiB"), std::string::npos);
  o.memory_limit_bytes = 64.0 * kBytesPerGib;  // 1e9 samples x 4 values x 8 bytes = 29.8 GiB
  EXPECT_EQ(validate(o, drive, *c4, *path), "");
}

// ---- the monitor ----

TEST(RunSize, MonitorCountsSamplesWithoutChangingTheRun) {
  const FeedDrive drive = paper000_feed_drive();
  const auto c = testing::controller("pid", drive, 1e-4);
  const DisturbanceSet none;
  SimulationOptions o;
  o.duration_s = 1.0;
  o.log_every = 7;
  const SimulationSummary plain = simulate(drive, none, *testing::butterfly(), *c, o);
  std::atomic<std::int64_t> done{0};
  const std::atomic<bool> cancel{false};
  o.monitor.samples_done = &done;
  o.monitor.cancel = &cancel;
  const SimulationSummary watched = simulate(drive, none, *testing::butterfly(), *c, o);
  EXPECT_EQ(done.load(), 10001);  // every sample instant, t = 0 to the duration
  EXPECT_FALSE(watched.interrupted);
  EXPECT_EQ(plain.metrics.axes[0].tracking.rms, watched.metrics.axes[0].tracking.rms);
  EXPECT_EQ(plain.metrics.contour.exact.max_abs, watched.metrics.contour.exact.max_abs);
  EXPECT_EQ(plain.metrics.axes[1].energy.net(), watched.metrics.axes[1].energy.net());
  EXPECT_EQ(plain.log.values, watched.log.values);
}

TEST(RunSize, CancelStopsARunAtTheNextCheck) {
  const FeedDrive drive = paper000_feed_drive();
  const auto c = testing::controller("pd", drive, 1e-4);
  SimulationOptions o;
  o.duration_s = 1.0;
  const std::atomic<bool> cancel{true};
  o.monitor.cancel = &cancel;
  const SimulationSummary s = simulate(drive, DisturbanceSet{}, *testing::butterfly(), *c, o);
  EXPECT_TRUE(s.interrupted);
  EXPECT_EQ(s.end_time_s, static_cast<double>(kMonitorStride) * 1e-4);
  EXPECT_NE(s.reason.find("interrupted"), std::string::npos);
}

// ---- through the binary ----

using feedtune::testing::snapshot;

class RunSizeCli : public testing::ScratchDirTest {
 protected:
  RunSizeCli() : ScratchDirTest("feedtune_run_size_") {}
  /// Runs `feedtune args` in the scratch folder (so default outputs land there).
  testing::CommandResult run_here(const std::string& args) const {
    return run_feedtune(
        "-c 'cd \"" + dir_.string() + "\" && exec " FEEDTUNE_BINARY " " + args + "'", "sh");
  }
  /// Expects exit 2, a message naming every part, and no file created or changed.
  void expect_refused(const std::string& args, const std::vector<std::string>& parts) const {
    const auto before = snapshot(dir_);
    const testing::CommandResult r = run_here(args);
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.output;
    for (const std::string& p : parts)
      EXPECT_NE(r.output.find(p), std::string::npos) << p << " in\n" << r.output;
    EXPECT_EQ(snapshot(dir_), before) << args;
    EXPECT_FALSE(std::filesystem::exists(dir_ / "results")) << args;
  }
  static std::string circle(const std::string& trajectory_extra,
                            const std::string& top_extra = "") {
    return R"({"name": "c", "sample_time_s": 1e-4, )" + top_extra +
           R"("trajectory": {"kind": "circle", "ramp_in_s": 0.25)" + trajectory_extra +
           R"(}, "controllers": [{"type": "pd"}]})";
  }
  static std::string gantry(const std::string& trajectory_extra,
                            const std::string& top_extra = R"("trials": 2, )") {
    return R"({"name": "g", "sample_time_s": 5e-5, )" + top_extra +
           R"("trajectory": {"kind": "circle", "ramp_in_s": 0.25)" + trajectory_extra +
           R"(}, "controllers": [{"name": "C1", "type": "gismc"}]})";
  }
  static std::string study(const std::string& trajectory_extra,
                           const std::string& base_extra = "") {
    return R"({"name": "st", "base": {"sample_time_s": 1e-4, )" + base_extra +
           R"("trajectory": {"kind": "circle", "ramp_in_s": 0.25)" + trajectory_extra +
           R"(}}, "seeds": [1, 2], "controllers": [{"name": "pd", "type": "pd"}]})";
  }
  static std::string tuning(const std::string& trajectory_extra) {
    return R"({"name": "tj", "controller": {"type": "pd"}, "free_gains": ["kp"],
      "scenario_set": {"base": {"sample_time_s": 1e-4, "trajectory": {"kind": "circle", "ramp_in_s": 0.25)" +
           trajectory_extra + R"(}}},
      "objectives": [{"metric": "rms_contour_error_um", "aggregate": "worst"}, {"metric": "energy_net_j", "aggregate": "mean"}],
      "budget": {"evaluations": 4}, "search": {"algorithm": "random", "front_points": 2}})";
  }
};

// The issue's two durations, in every command that runs simulations: the 429,496.8 s circle
// breaks the memory bound (224 GiB), the 1e7 s one the sample-count bound (1e11 samples).
TEST_F(RunSizeCli, LongRunsAreRefusedBeforeWorkInEveryCommand) {
  const std::vector<std::pair<std::string, std::vector<std::string>>> durations = {
      {"429496.8",
       {"/trajectory/duration_s", "429496.8", "4.295e+09 samples", "224 GiB", "bound of 2 GiB",
        "shorten the duration", "raise sample_time_s", "memory_limit_gib"}},
      {"1e7",
       {"/trajectory/duration_s", "1e+11 samples", "5.09 TiB", "bound of 1e+10 samples",
        "shorten the duration", "raise sample_time_s"}},
  };
  for (const auto& [duration, parts] : durations) {
    const std::string d = R"(, "duration_s": )" + duration;
    write("s.json", circle(d));
    expect_refused("simulate s.json", parts);
    expect_refused("simulate s.json --log run.csv --progress", parts);
    write("st.json", study(d));
    expect_refused("batch st.json", parts);
    write("tj.json", tuning(d));
    expect_refused("tune tj.json", parts);
    write("g.json", gantry(d));
    std::vector<std::string> gantry_parts = {"/trajectory/duration_s", "bound of"};
    expect_refused("trials g.json", gantry_parts);
  }
}

// The duration is named where the file sets it: at the top level, or the butterfly's period.
TEST_F(RunSizeCli, RefusalNamesTheFieldThatSetsTheDuration) {
  write("top.json", circle(R"(, "duration_s": 1e6)", R"("duration_s": 429496.8, )"));
  expect_refused("simulate top.json", {"top.json", "/duration_s: got 429496.8", "224 GiB"});
  write("b.json", R"({"sample_time_s": 1e-4, "trajectory": {"kind": "butterfly", "period_s": 2e6},
                      "controllers": [{"type": "pd"}]})");
  expect_refused("simulate b.json",
                 {"b.json", "/trajectory/period_s", "2e+10 samples", "bound of 1e+10 samples"});
  write("sub.json",
        circle(R"(, "duration_s": 1e6)", R"("substeps": 100, "memory_limit_gib": 1000, )"));
  expect_refused("simulate sub.json",
                 {"/substeps: got 100", "1e+12 integration steps", "1e+11 steps"});
  write("g.json", gantry(R"(, "duration_s": 1e5)", R"("trials": 100, "memory_limit_gib": 1000, )"));
  expect_refused("trials g.json", {"/trials: got 100", "integration steps", "x trials 100"});
}

TEST_F(RunSizeCli, TooShortASampleTimeGetsTheMinimum) {
  for (const std::string ts : {"1e-12", "1e-300", "5e-10"}) {
    write("s.json", R"({"sample_time_s": )" + ts +
                        R"(, "trajectory": {"kind": "circle"}, "controllers": [{"type": "pd"}]})");
    expect_refused("simulate s.json",
                   {"s.json", "/sample_time_s", "got " + ts, "must be >= 1e-09 s"});
    write("g.json", R"({"sample_time_s": )" + ts + R"(, "trajectory": {"kind": "circle"},
                        "controllers": [{"type": "gismc"}]})");
    expect_refused("trials g.json", {"g.json", "/sample_time_s", "must be >= 1e-09 s"});
  }
}

// A run that fits but whose log does not names --log-every; a larger --log-every or a higher
// bound lets it run. The bound is lowered to a fraction of a MiB so nothing large is made.
TEST_F(RunSizeCli, ALogBeyondTheBoundNamesLogEvery) {
  // 1 s at 10 kHz: 560 KB of metrics, under the 0.0006 GiB (629 KiB) bound; a log of every
  // sample adds 1e4 rows x 12 columns x (8 + 24) bytes = 3.8 MB.
  write("s.json", circle(R"(, "duration_s": 1.0)", R"("memory_limit_gib": 0.0006, )"));
  expect_refused(
      "simulate s.json --log run.csv",
      {"s.json", "--log-every: got 1", "more than the bound of 629 KiB", "a larger --log-every"});
  const testing::CommandResult r =
      run_here("simulate s.json --log run.csv --log-every 100 -q -o ok.json");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  write("g.json", gantry(R"(, "duration_s": 0.5)", R"("memory_limit_gib": 0.001, )"));
  expect_refused("trials g.json --log trials_run.csv",
                 {"g.json", "--log-every: got 1", "a larger --log-every"});
}

// Jobs checked alone fit; --jobs N runs N at once, and their sum is bounded too.
TEST_F(RunSizeCli, ConcurrentJobsAreBoundedTogether) {
  // Each 1 s job keeps 560 KB; the bound 0.0006 GiB (629 KiB) admits one at a time.
  write("st.json", study(R"(, "duration_s": 1.0)", R"("memory_limit_gib": 0.0006, )"));
  expect_refused("batch st.json --jobs 2",
                 {"st.json", "--jobs: got 2", "2 jobs at once", "fewer --jobs"});
  const testing::CommandResult r = run_here("batch st.json --jobs 1 -q -o ok.json");
  EXPECT_EQ(r.exit_code, 0) << r.output;
}

// A study whose factors cross into more jobs than kMaxStudyJobs is refused before any job is
// expanded (101^3 = 1,030,301 crossed jobs; each factor entry is tiny).
TEST_F(RunSizeCli, TooManyStudyJobsAreRefusedBeforeExpansion) {
  std::string seeds, trajectories, sensors;
  for (int i = 0; i <= 100; ++i) {
    const std::string sep = i ? ", " : "";
    seeds += sep + std::to_string(i);
    trajectories +=
        sep + R"({"name": "t)" + std::to_string(i) + R"(", "trajectory": {"kind": "circle"}})";
    sensors += sep + R"({"name": "s)" + std::to_string(i) + R"("})";
  }
  write("st.json", R"({"name": "st", "base": {"trajectory": {"kind": "circle"}}, "seeds": [)" +
                       seeds + R"(], "trajectories": [)" + trajectories + R"(], "sensors": [)" +
                       sensors + R"(], "controllers": [{"name": "pd", "type": "pd"}]})");
  expect_refused("batch st.json",
                 {"st.json", "1.03e+06 jobs", "more than 1000000", "pair or exclude"});
}

TEST_F(RunSizeCli, ProgressLinesWithProgressNoneWithQuiet) {
  write("s.json", circle(R"(, "duration_s": 0.5)"));
  const testing::CommandResult shown = run_here("simulate s.json --progress -o a.json");
  EXPECT_EQ(shown.exit_code, 0) << shown.output;
  EXPECT_NE(shown.output.find("[100.0%] 5e+03 of 5e+03 samples"), std::string::npos)
      << shown.output;
  EXPECT_NE(shown.output.find("samples/s"), std::string::npos);
  const testing::CommandResult quiet = run_here("simulate s.json --progress -q -o b.json");
  EXPECT_EQ(quiet.exit_code, 0);
  EXPECT_EQ(quiet.output, "");
  // Not a terminal and no --progress: no progress line either.
  const testing::CommandResult plain = run_here("simulate s.json -o c.json");
  EXPECT_EQ(plain.output.find("samples/s"), std::string::npos) << plain.output;

  write("g.json", gantry(R"(, "duration_s": 0.3)"));
  const testing::CommandResult trials = run_here("trials g.json --progress -o g_out.json");
  EXPECT_EQ(trials.exit_code, 0) << trials.output;
  // 2 trials x (6000 + 1) sample instants.
  EXPECT_NE(trials.output.find("[100.0%] 1.2e+04 of 1.2e+04 samples"), std::string::npos)
      << trials.output;
  EXPECT_EQ(run_here("trials g.json --progress -q -o g_q.json").output, "");
}

// Ctrl-C during a long simulate or trials run: exit 130, "interrupted", nothing written.
TEST_F(RunSizeCli, InterruptStopsCleanlyAndWritesNothing) {
  // Long enough never to finish before the signal (seconds, not milliseconds): 1e7 samples of
  // PD (320 MB reserved, barely touched) and 5 gantry trials of 4e5 samples (42 MB).
  write("s.json", circle(R"(, "duration_s": 1000)"));
  write("g.json", gantry(R"(, "duration_s": 20)", R"("trials": 5, )"));
  for (const std::string command : {"simulate s.json", "trials g.json"}) {
    const auto before = snapshot(dir_);
    const std::string err = path("err.txt");
    // The progress line appears once the SIGINT handler is installed: wait for it.
    const pid_t pid = fork();
    if (pid == 0) {
      if (chdir(dir_.c_str()) != 0 || !std::freopen("/dev/null", "w", stdout) ||
          !std::freopen(err.c_str(), "w", stderr)) {
        _exit(126);
      }
      const std::string line = std::string(FEEDTUNE_BINARY) + " " + command + " --progress";
      execl("/bin/sh", "sh", "-c", ("exec " + line).c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    ASSERT_GT(pid, 0);
    for (;;) {
      std::ifstream in(err);
      const std::string text((std::istreambuf_iterator<char>(in)), {});
      if (text.find("samples") != std::string::npos) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ASSERT_EQ(kill(pid, SIGINT), 0);
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status)) << command;
    EXPECT_EQ(WEXITSTATUS(status), 130) << command;
    std::ifstream in(err);
    const std::string text((std::istreambuf_iterator<char>(in)), {});
    EXPECT_NE(text.find("interrupted: nothing written"), std::string::npos) << text;
    std::filesystem::remove(err);
    EXPECT_EQ(snapshot(dir_), before) << command;
    EXPECT_FALSE(std::filesystem::exists(dir_ / "results")) << command;
  }
}

}  // namespace
}  // namespace feedtune
