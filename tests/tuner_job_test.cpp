// The tuner on real simulations: job files (every bad field named), thread-count
// independence on the scenario set, the paper 000 claims (beats random search at equal budget;
// finds gains that dominate Table 3's), and `feedtune tune` interrupted by SIGINT or SIGKILL
// then resumed equals an uninterrupted run.

#include "cli_support.h"
#include "analysis/frequency_response.h"
#include "core/input_error.h"
#include "tune_json.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <map>
#include <set>
#include <thread>

namespace feedtune {
namespace {

namespace fs = std::filesystem;
using testing::CommandResult;
using testing::count_lines;
using testing::read_json;
using testing::run_feedtune;
using testing::start_feedtune;

const std::string kSource = FEEDTUNE_SOURCE_DIR;

class TunerJobTest : public testing::ScratchDirTest {
 protected:
  TunerJobTest() : ScratchDirTest("feedtune_tune_") {}
  nlohmann::json quick() const { return read_json(kSource + "/scenarios/tune/pd_quick.json"); }
  /// Loads a mutated job and returns the InputError's message ("" if it loaded).
  std::string error_of(const nlohmann::json& job) const {
    try {
      load_tuning_job(write("job.json", job));
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
};

TEST_F(TunerJobTest, EveryShippedJobLoads) {
  int loaded = 0;
  for (const auto& entry : fs::directory_iterator(kSource + "/scenarios/tune")) {
    if (entry.path().extension() != ".json") continue;
    const TuningJob job = load_tuning_job(entry.path().string());
    EXPECT_GE(job.free_gains.size(), 1) << entry.path();
    EXPECT_GE(job.scenario_set.jobs.size(), 1u) << entry.path();
    ++loaded;
  }
  EXPECT_GE(loaded, 3);
}

TEST_F(TunerJobTest, BadFieldsAreNamed) {
  struct Case {
    std::function<void(nlohmann::json&)> mutate;
    std::string pointer, words;
  };
  const std::vector<Case> cases = {
      {[](nlohmann::json& j) { j["free_gains"][0]["name"] = "kq"; }, "/free_gains/0/name", "expected one of"},
      {[](nlohmann::json& j) { j["free_gains"][0]["upper"] = 1e12; }, "/free_gains/0/lower", "admissible range"},
      {[](nlohmann::json& j) { j["free_gains"] = nlohmann::json::array(); }, "/free_gains", "at least one"},
      {[](nlohmann::json& j) { j["free_gains"][1] = "kp"; }, "/free_gains/1", "once"},
      {[](nlohmann::json& j) { j["objectives"].erase(1); }, "/objectives", "2 or 3"},
      {[](nlohmann::json& j) { j["objectives"][0]["metric"] = "contour"; }, "/objectives/0/metric", "expected one of"},
      {[](nlohmann::json& j) { j["objectives"][1]["aggregate"] = "median"; }, "/objectives/1/aggregate", "percentile"},
      {[](nlohmann::json& j) { j["constraints"][0].erase("max"); }, "/constraints/0/max", ""},
      {[](nlohmann::json& j) { j["search"]["algorithm"] = "pso"; }, "/search/algorithm", "crs2"},
      {[](nlohmann::json& j) { j["budget"]["evaluations"] = 2; }, "/budget", "front point"},
      // Population algorithms: pagmo's size rules, and a budget of two populations at least.
      {[](nlohmann::json& j) { j["search"] = {{"algorithm", "nsga2"}, {"population", 10}}; }, "/search/population",
       "multiple of 4"},
      {[](nlohmann::json& j) { j["search"] = {{"algorithm", "nsga2"}, {"population", 4}}; }, "/search/population",
       "at least 8"},
      {[](nlohmann::json& j) { j["search"] = {{"algorithm", "moead"}, {"population", 3}}; }, "/search/population",
       "at least 4"},
      {[](nlohmann::json& j) { j["search"] = {{"algorithm", "nspso"}, {"population", 24}}; }, "/budget",
       "at least 2 populations (48 evaluations"},
      {[](nlohmann::json& j) {
         j["search"] = {{"algorithm", "nsga2"}};
         j["budget"]["evaluations"] = 12;
       },
       "/budget", "population of 8"},
      {[](nlohmann::json& j) { j["search"] = {{"algorithm", "nsga2"}, {"population_share", 1.5}}; },
       "/search/population_share", "(0, 1]"},
      // The population run gets half of the 40 evaluations: 20, less than 2 populations of 12.
      {[](nlohmann::json& j) {
         j["search"] = {{"algorithm", "moead"}, {"population", 12}, {"population_share", 0.5}};
       },
       "/budget", "got 20"},
      {[](nlohmann::json& j) { j["scenario_set"]["controllers"] = {{{"type", "pd"}}}; }, "/scenario_set/controllers", "tuned"},
      {[](nlohmann::json& j) { j["scenario_set"]["plants"][1]["disturbances"][0]["mass"] = "x"; }, "/disturbances", ""},
      {[](nlohmann::json& j) { j["controller"]["type"] = "lqr"; }, "/controller/type", "expected one of"},
      {[](nlohmann::json& j) { j["controller"]["gains"] = {{"kp", -1.0}}; }, "/controller/gains/kp", ""},
      {[](nlohmann::json& j) { j["hypervolume"] = {{"reference_point", {1.0}}}; }, "/hypervolume/reference_point", "2 numbers"},
      {[](nlohmann::json& j) { j["seeed"] = 3; }, "/seeed", ""},
      {[](nlohmann::json& j) {
         for (const char* m : {"peak_force_n", "rms_error_um"}) j["objectives"].push_back({{"metric", m}});
       },
       "/objectives", "2 or 3"},
      {[](nlohmann::json& j) { j["objectives"].push_back(j["objectives"][0]); }, "/objectives/2", "same objective twice"},
      {[](nlohmann::json& j) {
         j["objectives"].push_back({{"metric", "peak_force_n"}});
         j["search"]["scalarization"] = "epsilon_constraint";
       },
       "/search/scalarization", "3 objectives"},
      // Objective 0 is declared log: its reference needs a logarithm (value and rule named).
      {[](nlohmann::json& j) { j["hypervolume"] = {{"reference_point", {-2.0, 100.0}}}; }, "/hypervolume/reference_point/0",
       "-2"},
      {[](nlohmann::json& j) { j["hypervolume"] = {{"reference_point", {0.0, 100.0}}}; }, "/hypervolume/reference_point/0",
       "must be > 0"},
      // A metric some scenario of the set cannot give, as an objective or a constraint: the
      // scenario and the reason are named (here: a circle is no move; a sliding-mode controller
      // has no analytic loop).
      {[](nlohmann::json& j) { j["objectives"][1]["metric"] = "overshoot_percent"; }, "/objectives/1/metric",
       "scenario 0 of the set"},
      {[](nlohmann::json& j) { j["constraints"][0]["metric"] = "settling_time_s"; }, "/constraints/0/metric",
       "point-to-point move"},
      {[](nlohmann::json& j) {
         j["controller"] = {{"type", "artsm"}};
         j["free_gains"] = {"lam1"};
         j["constraints"].push_back({{"metric", "sensitivity_peak_db"}, {"max", 6.0}});
       },
       "/constraints/1/metric", "not artsm"},
  };
  for (const Case& c : cases) {
    nlohmann::json job = quick();
    c.mutate(job);
    const std::string message = error_of(job);
    EXPECT_NE(message.find("job.json"), std::string::npos) << message;
    EXPECT_NE(message.find(c.pointer), std::string::npos) << c.pointer << ": " << message;
    EXPECT_NE(message.find(c.words), std::string::npos) << c.words << ": " << message;
  }
  // Through the binary: exit 2, nothing written.
  nlohmann::json bad = quick();
  bad["objectives"][0]["metric"] = "contour";
  const CommandResult r = run_feedtune("tune " + write("bad.json", bad) + " -q -o " + path("out.json"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_FALSE(fs::exists(path("out.json")));
}

// A linear objective's reference may have any sign (energy excess below zero): it loads and
// bounds the hypervolume as given; a log objective's non-positive reference is refused through
// the binary, naming the pointer, value and rule, with nothing written.
TEST_F(TunerJobTest, HypervolumeReferencesOfEitherSign) {
  nlohmann::json job = quick();
  job["objectives"][1] = {{"metric", "energy_excess_j"}, {"aggregate", "worst"}};
  job["hypervolume"] = {{"reference_point", {50.0, -1.5}}};
  const TuningJob j = load_tuning_job(write("negative.json", job));
  ASSERT_TRUE(j.reference_point.has_value());
  EXPECT_EQ(*j.reference_point, (ObjectiveVector{50.0, -1.5}));

  job["hypervolume"] = {{"reference_point", {-50.0, -1.5}}};
  const std::string bad = write("bad.json", job);
  const auto before = testing::snapshot(dir_);
  const CommandResult r = run_feedtune("tune " + bad + " -q -o " + path("out.json"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  for (const char* needle : {"bad.json", "/hypervolume/reference_point/0", "-50", "log", "> 0"})
    EXPECT_NE(r.output.find(needle), std::string::npos) << needle << " in " << r.output;
  EXPECT_EQ(testing::snapshot(dir_), before) << "a file was created, changed or removed";
}

// A checkpoint line as the two-objective tuner wrote it before objectives became a vector
// still reads back (the checkpoint format is unchanged for two objectives).
TEST_F(TunerJobTest, TwoObjectiveCheckpointRecordsStillRead) {
  const nlohmann::ordered_json line = nlohmann::ordered_json::parse(
      R"({"run":2,"index":5,"x":[0.25,0.5],"gains":{"kp":1e6,"kd":300.0},"status":"feasible","reason":"",)"
      R"("objectives":[12.5,131.25],"constraints":[0.0],"completed_fraction":1.0,"wall_time_s":0.02})");
  const Evaluation e = evaluation_from_json(line);
  EXPECT_EQ(e.objectives, (ObjectiveVector{12.5, 131.25}));
  EXPECT_TRUE(e.feasible);
  EXPECT_EQ(e.run, 2);
  EXPECT_EQ(e.index, 5);
}

TEST_F(TunerJobTest, ConstraintsTightenTheAbortBounds) {
  nlohmann::json job = quick();
  job["constraints"] = {{{"metric", "max_contour_error_um"}, {"aggregate", "worst"}, {"max", 40.0}},
                        {{"metric", "saturation_time_s"}, {"max", 0.02}}};
  const TuningJob j = load_tuning_job(write("job.json", job));
  for (const BatchJob& b : j.scenario_set.jobs) {
    EXPECT_DOUBLE_EQ(b.scenario.options.abort.max_contour_error_m, 40e-6);
    EXPECT_DOUBLE_EQ(b.scenario.options.abort.max_saturation_time_s, 0.02);
  }
}

TEST_F(TunerJobTest, ThreadCountDoesNotChangeTheResult) {
  nlohmann::json job = quick();
  job["budget"]["evaluations"] = 16;
  const TuningJob j = load_tuning_job(write("job.json", job));
  TuningOptions one, two;
  one.threads = 1;
  two.threads = 2;
  const TuningResult a = run_tuning(j, one), b = run_tuning(j, two);
  ASSERT_EQ(a.archive.size(), b.archive.size());
  for (std::size_t i = 0; i < a.archive.size(); ++i) {
    EXPECT_EQ(a.archive[i].x, b.archive[i].x) << i;
    EXPECT_EQ(a.archive[i].objectives, b.archive[i].objectives) << i;
  }
  EXPECT_EQ(a.front, b.front);
}

TEST_F(TunerJobTest, FailedGainsAreRecordedWithTheirReason) {
  // kp down to 1e3 N/m cannot hold the 300 N disturbance inside the 5 mm abort bound.
  nlohmann::json job = quick();
  job["free_gains"][0]["lower"] = 1e3;
  job["controller"]["gains"] = {{"kp", 1e3}};
  job["budget"]["evaluations"] = 40;
  const TuningResult r = run_tuning(load_tuning_job(write("job.json", job)), TuningOptions{});
  const Evaluation& reference = r.archive[static_cast<std::size_t>(r.reference)];
  EXPECT_FALSE(reference.feasible);
  EXPECT_EQ(reference.status, "out_of_bounds") << reference.reason;
  EXPECT_NE(reference.reason.find("scenario 0"), std::string::npos) << reference.reason;
  EXPECT_LT(reference.completed_fraction, 1.0);
  EXPECT_FALSE(r.front.empty()) << "the search climbs out of the failing region";
}

// A bound on the analytic loop's sensitivity peak (modulus margin 1 / 10^(3.5 / 20) = 0.67):
// every evaluation's value is the worst channel over both plants, recomputed here from the
// analysis for the reference gains, and the bound decides feasibility.
TEST_F(TunerJobTest, ASensitivityPeakBoundDecidesFeasibility) {
  nlohmann::json job = quick();
  constexpr double kBoundDb = 3.5;
  job["constraints"].push_back({{"metric", "sensitivity_peak_db"}, {"max", kBoundDb}});
  job["budget"]["evaluations"] = 16;
  const TuningJob loaded = load_tuning_job(write("job.json", job));
  const TuningResult r = run_tuning(loaded, TuningOptions{});
  const Evaluation& reference = r.archive[static_cast<std::size_t>(r.reference)];
  double worst = 0.0;
  for (const BatchJob& j : loaded.scenario_set.jobs) {
    for (int c = 0; c < j.scenario.truth->channels(); ++c) {
      const SensitivityPeak peak = sensitivity_peak(j.scenario, *j.scenario.controllers.front().controller, c,
                                                    ExcitationOptions{}.velocity_m_s);
      ASSERT_TRUE(peak.available) << peak.reason;
      worst = std::max(worst, peak.peak_db);
    }
  }
  ASSERT_EQ(reference.constraints.size(), 2u);
  EXPECT_DOUBLE_EQ(reference.constraints[1], worst);
  int feasible = 0, bounded = 0;
  for (const Evaluation& e : r.archive) {
    if (e.status == "feasible") {
      ++feasible;
      EXPECT_LE(e.constraints[1], kBoundDb);
    }
    if (e.status == "constraint" && e.reason.find("sensitivity_peak_db") != std::string::npos) {
      ++bounded;
      EXPECT_GT(e.constraints[1], kBoundDb);
    }
  }
  EXPECT_GT(feasible, 0);
  EXPECT_GT(bounded, 0) << "the bound is active on this job";
}

TEST_F(TunerJobTest, AnIdentifiedPlantAndItsUncertaintySetAreAScenarioSet) {
  // Log a PD run, identify the plant, and tune over the identified plant and the two ends of
  // its 95% intervals: the study entries `feedtune identify` writes drop in as `plants`.
  const std::string scenario = kSource + "/scenarios/identification/pd_butterfly_20khz.json";
  ASSERT_EQ(run_feedtune("simulate " + scenario + " -q -o " + path("sim.json") + " --log " + path("log.csv")).exit_code, 0);
  const CommandResult id = run_feedtune("identify " + path("log.csv") + " -q --estimator equation -o " + path("id.json"));
  ASSERT_EQ(id.exit_code, 0) << id.output;
  nlohmann::json job = quick();
  job["scenario_set"]["plants"] = read_json(path("id.json"))["uncertainty"]["plants"];
  job["budget"]["evaluations"] = 12;
  const TuningJob j = load_tuning_job(write("job.json", job));
  ASSERT_EQ(j.scenario_set.jobs.size(), 3u);
  EXPECT_NE(j.scenario_set.jobs[1].scenario.description.find("identified_lower"), std::string::npos);
  const TuningResult r = run_tuning(j, TuningOptions{});
  EXPECT_TRUE(r.archive[static_cast<std::size_t>(r.reference)].feasible);
  EXPECT_FALSE(r.front.empty());
}

// Paper 000 scenario, the proposed controller, Table 3 gains as the reference (issue 7's two
// claims). 60 evaluations each: the tuner's default algorithm against random search.
TEST_F(TunerJobTest, Paper000TunerBeatsRandomSearchAndDominatesTable3) {
  TuningJob job = load_tuning_job(kSource + "/scenarios/tune/paper000_artsm.json");
  job.budget.evaluations = 60;
  TuningOptions options;
  options.threads = 2;
  const TuningResult tuned = run_tuning(job, options);
  job.search.algorithm = SearchAlgorithm::kRandom;
  const TuningResult random = run_tuning(job, options);
  EXPECT_GT(tuned.hypervolume, random.hypervolume);
  EXPECT_GT(tuned.hypervolume_raw, random.hypervolume_raw);
  std::printf("paper 000, 60 evaluations: hypervolume %.6g (tuner) vs %.6g (random) in the declared scale, %.6g vs "
              "%.6g raw\n",
              tuned.hypervolume, random.hypervolume, tuned.hypervolume_raw, random.hypervolume_raw);

  const Evaluation& table3 = tuned.archive[static_cast<std::size_t>(tuned.reference)];
  ASSERT_TRUE(table3.feasible) << table3.reason;
  int dominating = 0;
  for (const int i : tuned.front) {
    const Evaluation& e = tuned.archive[static_cast<std::size_t>(i)];
    if (dominates(e.objectives, table3.objectives)) {
      ++dominating;
      std::printf("  dominates Table 3: %.4g um vs %.4g um, %.6g J vs %.6g J\n", e.objectives[0], table3.objectives[0],
                  e.objectives[1], table3.objectives[1]);
    }
  }
  EXPECT_GT(dominating, 0);
}

// On realistic hardware (scenarios/tune/paper000_artsm_realistic.json: 20 kHz, 0.5 um encoder,
// 200 Hz observer, a sample of delay, 2 kN) the gains the ideal-sensor job finds most accurate
// saturate the force and break the job's constraint, while Table 3's hold; tuned on that
// hardware, BOBYQA from Table 3 finds gains that dominate it (results/paper000_tuning.md).
TEST_F(TunerJobTest, RealisticHardwareRejectsIdealSensorGainsAndTuningDominatesTable3) {
  TuningJob job = load_tuning_job(kSource + "/scenarios/tune/paper000_artsm_realistic.json");
  const Evaluator evaluator(job);
  GainVector ideal_best = job.free_gains;  // the ideal-sensor job's most accurate point
  ideal_best.set("lam1", 1e8);
  ideal_best.set("lam2", 21932.0);
  ideal_best.set("lam", 6678.0);
  ideal_best.set("eta_p_inv_0", 6000.0);
  ideal_best.set("eta_i_inv_0", 1e-3);
  std::vector<double> x(static_cast<std::size_t>(ideal_best.size()));
  for (int i = 0; i < ideal_best.size(); ++i) x[static_cast<std::size_t>(i)] = ideal_best.normalized(i);
  const std::optional<Evaluation> rejected = evaluator.evaluate(x, 2, nullptr);
  ASSERT_TRUE(rejected.has_value());
  EXPECT_FALSE(rejected->feasible);
  EXPECT_NE(rejected->reason.find("saturated"), std::string::npos) << rejected->status << ": " << rejected->reason;

  job.budget.evaluations = 60;
  TuningOptions options;
  options.threads = 2;
  const TuningResult tuned = run_tuning(job, options);
  const Evaluation& table3 = tuned.archive[static_cast<std::size_t>(tuned.reference)];
  ASSERT_TRUE(table3.feasible) << table3.reason;
  int dominating = 0;
  for (const int i : tuned.front) {
    dominating += dominates(tuned.archive[static_cast<std::size_t>(i)].objectives, table3.objectives);
  }
  std::printf("realistic hardware, 60 evaluations: %d front points dominate Table 3 (%.4g um, %.4g J excess)\n",
              dominating, table3.objectives[0], table3.objectives[1]);
  EXPECT_GT(dominating, 0);
}

// The realistic main jobs (scenarios/tune/realistic_set.json for ARTSM, realistic_set_pd.json
// for PD with feedforward) are issue 17's matrix: butterfly, circle and cardioid x three
// disturbance sets, on 20 kHz hardware with a 0.5 um encoder, computation delay, a force limit,
// and a chattering constraint. Their reference gains hold every constraint on all nine
// scenarios, and Table 3's ARTSM is more than 100x more accurate in worst-case RMS contour error
// than the default PD there (0.16 um against 84 um when this was written).
TEST_F(TunerJobTest, RealisticSetJobsCoverTheMatrixAndTheirReferencesAreFeasible) {
  std::map<std::string, double> worst_rms_um;
  for (const char* name : {"realistic_set", "realistic_set_pd"}) {
    const TuningJob job = load_tuning_job(kSource + "/scenarios/tune/" + name + ".json");
    ASSERT_EQ(job.scenario_set.jobs.size(), 9u) << name;
    std::set<std::pair<std::string, std::string>> cells;
    for (const BatchJob& j : job.scenario_set.jobs) {
      const Scenario& s = j.scenario;
      EXPECT_DOUBLE_EQ(s.options.sample_time_s, 5e-5) << name;
      EXPECT_DOUBLE_EQ(s.options.sensor.encoder_resolution_m, 0.5e-6) << name;
      EXPECT_TRUE(s.options.actuator.computation_delay) << name;
      EXPECT_DOUBLE_EQ(s.options.actuator.force_limit_n, 2000.0) << name;
      std::string disturbance;
      for (const auto& [factor, label] : j.labels) {
        if (factor == "disturbances") disturbance = label;
      }
      cells.insert({std::string(s.trajectory->name()), disturbance});
    }
    std::set<std::string> paths, sets;
    for (const auto& [path, set] : cells) {
      paths.insert(path);
      sets.insert(set);
    }
    EXPECT_EQ(cells.size(), 9u) << name << ": every path under every disturbance set";
    EXPECT_EQ(paths, (std::set<std::string>{"butterfly", "circle", "cardioid"})) << name;
    EXPECT_EQ(sets.size(), 3u) << name;
    bool chattering = false, saturation = false;
    for (const ConstraintSpec& c : job.constraints) {
      chattering = chattering || c.metric == Metric::kChatterBandPowerN2;
      saturation = saturation || (c.metric == Metric::kSaturationTimeS && c.limit == 0.0);
    }
    EXPECT_TRUE(chattering && saturation) << name;
    ASSERT_EQ(job.objectives.front().metric, Metric::kRmsContourErrorUm) << name;

    const Evaluator evaluator(job);
    const std::optional<Evaluation> reference = evaluator.evaluate(evaluator.reference_x(), 2, nullptr);
    ASSERT_TRUE(reference.has_value()) << name;
    EXPECT_TRUE(reference->feasible) << name << ": " << reference->status << " " << reference->reason;
    EXPECT_DOUBLE_EQ(reference->completed_fraction, 1.0) << name;
    worst_rms_um[name] = reference->objectives.front();
  }
  EXPECT_LT(100.0 * worst_rms_um["realistic_set"], worst_rms_um["realistic_set_pd"])
      << worst_rms_um["realistic_set"] << " um against " << worst_rms_um["realistic_set_pd"] << " um";
}

// Interrupting the binary at any point and resuming gives the uninterrupted front.
class TunerResumeTest : public TunerJobTest {
 protected:
  std::string job_file() const {
    nlohmann::json job = quick();
    job["budget"]["evaluations"] = 60;
    // Longer evaluations (about 0.1 s) so the process can be stopped part-way.
    job["scenario_set"]["base"]["sample_time_s"] = 5e-5;
    job["scenario_set"]["base"]["trajectory"]["duration_s"] = 1.5;
    return write("slow.json", job);
  }
  static std::string comparable(nlohmann::json j) {
    for (const char* key : {"context", "wall_time_s", "evaluations_per_s", "mean_evaluation_s", "replayed_count"}) j.erase(key);
    for (auto& e : j["evaluations"]) e.erase("wall_time_s");
    j.erase("points_scenario_file");
    return j.dump();
  }
  void interrupt(int signal, const std::string& out, int after_lines,
                 const std::vector<std::string>& extra = {}) const {
    std::vector<std::string> args = {"tune", job_file(), "-q", "--jobs", "2", "-o", out};
    args.insert(args.end(), extra.begin(), extra.end());
    const pid_t pid = start_feedtune(args);
    const std::string checkpoint = out + ".checkpoint.jsonl";
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(300);
    while (count_lines(checkpoint) < after_lines && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    kill(pid, signal);
    int status = 0;
    waitpid(pid, &status, 0);
    if (signal == SIGKILL) {
      ASSERT_TRUE(WIFSIGNALED(status)) << "the job finished before it could be killed";
      EXPECT_FALSE(fs::exists(out)) << "no results file before the job ends";
    } else {
      ASSERT_TRUE(WIFEXITED(status));
      EXPECT_EQ(WEXITSTATUS(status), 130);
      const nlohmann::json partial = read_json(out);
      EXPECT_EQ(partial["complete"], false);
      EXPECT_GE(partial["evaluations_count"].get<int>(), after_lines - 1);
    }
  }
};

TEST_F(TunerResumeTest, SigkillThenResumeEqualsUninterruptedRun) {
  ASSERT_EQ(run_feedtune("tune " + job_file() + " -q --jobs 2 -o " + path("full.json")).exit_code, 0);
  interrupt(SIGKILL, path("killed.json"), 15);
  const CommandResult r = run_feedtune("tune " + job_file() + " --resume --jobs 2 -o " + path("killed.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("from the checkpoint"), std::string::npos) << r.output;
  EXPECT_EQ(comparable(read_json(path("killed.json"))), comparable(read_json(path("full.json"))));
  EXPECT_FALSE(fs::exists(path("killed.json") + ".checkpoint.jsonl")) << "removed once complete";
  // The comparison covers points answered from the archive (BOBYQA runs restart from archive
  // points).
  EXPECT_GT(read_json(path("full.json"))["archive_hits"].get<int>(), 0);
}

// The same for each population algorithm (pagmo2's), chosen on the command line: the kill
// lands inside a generation, and the resumed run replays the checkpoint and evolves on.
TEST_F(TunerResumeTest, SigkillThenResumeEqualsUninterruptedRunForEachPopulationAlgorithm) {
  for (const std::string algorithm : {"nsga2", "moead", "nspso"}) {
    const std::string full = path("full_" + algorithm + ".json"), killed = path("killed_" + algorithm + ".json");
    const std::string choose = " --algorithm " + algorithm;
    ASSERT_EQ(run_feedtune("tune " + job_file() + " -q --jobs 2 -o " + full + choose).exit_code, 0) << algorithm;
    interrupt(SIGKILL, killed, 25, {"--algorithm", algorithm});
    const CommandResult r = run_feedtune("tune " + job_file() + " --resume --jobs 1 -o " + killed + choose);
    ASSERT_EQ(r.exit_code, 0) << algorithm << ": " << r.output;
    EXPECT_NE(r.output.find("from the checkpoint"), std::string::npos) << r.output;
    const nlohmann::json finished = read_json(full);
    EXPECT_EQ(finished["job"]["search"]["algorithm"], algorithm);
    EXPECT_EQ(comparable(read_json(killed)), comparable(finished)) << algorithm;
  }
}

TEST_F(TunerResumeTest, SigintWritesPartialResultsAndResumes) {
  interrupt(SIGINT, path("stopped.json"), 20);
  ASSERT_EQ(run_feedtune("tune " + job_file() + " -q --resume --jobs 1 -o " + path("stopped.json")).exit_code, 0);
  ASSERT_EQ(run_feedtune("tune " + job_file() + " -q --jobs 2 -o " + path("full.json")).exit_code, 0);
  EXPECT_EQ(comparable(read_json(path("stopped.json"))), comparable(read_json(path("full.json"))));
}

TEST_F(TunerResumeTest, ForeignCheckpointIsRefused) {
  const std::string out = path("r.json");
  std::ofstream(out + ".checkpoint.jsonl") << nlohmann::json{{"feedtune_checkpoint", 1}, {"job_fingerprint", "0000"}}.dump() << "\n";
  const CommandResult r = run_feedtune("tune " + job_file() + " -q --resume -o " + out);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("another version"), std::string::npos) << r.output;
}

// The shipped three-objective job through the binary: three objectives per point, a
// non-dominated front in 3-D, a positive 3-D hypervolume, runs at positions on the simplex.
TEST_F(TunerJobTest, ThreeObjectiveJobRunsThroughTheBinary) {
  const CommandResult r = run_feedtune(
      "tune " + kSource + "/scenarios/tune/three_objectives.json --jobs 2 -o " + path("t3.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("in the declared scale"), std::string::npos) << r.output;
  const nlohmann::json results = read_json(path("t3.json"));
  ASSERT_EQ(results["job"]["objectives"].size(), 3u);
  std::vector<ObjectiveVector> feasible;
  for (const auto& e : results["evaluations"]) {
    ASSERT_EQ(e["objectives"].size(), 3u) << e.dump();
    if (e["status"] == "feasible") feasible.push_back(e["objectives"].get<ObjectiveVector>());
  }
  EXPECT_GT(results["hypervolume"].get<double>(), 0.0);
  EXPECT_GT(results["hypervolume_raw"].get<double>(), 0.0);
  EXPECT_EQ(results["reference_point"].size(), 3u);
  const std::vector<int> front = results["front"].get<std::vector<int>>();
  ASSERT_GE(front.size(), 3u);
  std::vector<ObjectiveVector> points;
  for (const int i : front)
    points.push_back(
        results["evaluations"][static_cast<std::size_t>(i)]["objectives"].get<ObjectiveVector>());
  // No front point dominates another, and every feasible evaluation is matched or dominated by one.
  for (const ObjectiveVector& a : points) {
    for (const ObjectiveVector& b : points) EXPECT_FALSE(dominates(a, b));
  }
  for (const ObjectiveVector& f : feasible) {
    const bool covered = std::any_of(points.begin(), points.end(), [&](const ObjectiveVector& p) {
      return p == f || dominates(p, f);
    });
    EXPECT_TRUE(covered);
  }
  int anchors = 0, placed = 0;
  for (const auto& run : results["runs"]) {
    anchors += run["role"].get<std::string>().rfind("anchor", 0) == 0;
    placed += run["role"].get<std::string>().rfind("gap", 0) != 0 && run.contains("position") &&
              run["position"].size() == 3;
  }
  EXPECT_EQ(anchors, 3);
  EXPECT_EQ(placed, 6) << "front_points 9: the 6 points of the h = 2 grid on the triangle";
  EXPECT_FALSE(results["points"]["best_objective_2"].is_null());
  // The chosen points' scenario carries the third objective's best as a fifth controller.
  const nlohmann::json chosen = read_json(path(results["points_scenario_file"].get<std::string>()));
  ASSERT_EQ(chosen["controllers"].size(), 5u);
  EXPECT_EQ(chosen["controllers"][4]["name"], "best_objective_2");
}

TEST_F(TunerJobTest, ChosenPointsScenarioRunsAsItIs) {
  nlohmann::json job = quick();
  job["budget"]["evaluations"] = 12;
  const CommandResult r =
      run_feedtune("tune " + write("job.json", job) + " -q -o " + path("t.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json results = read_json(path("t.json"));
  EXPECT_EQ(results["kind"], "tune");
  EXPECT_EQ(results["schema_version"], 1);
  const std::string points = path(results["points_scenario_file"].get<std::string>());
  const CommandResult sim = run_feedtune("simulate " + points + " -q -o " + path("sim.json"));
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  const nlohmann::json runs = read_json(path("sim.json"))["runs"];
  ASSERT_GE(runs.size(), 2u);
  EXPECT_EQ(runs[0]["controller"], "reference");
  // The scenario is the set's first: its knee run reproduces the archive's per-scenario value
  // only through the aggregate, but the reference's gains are the job's.
  EXPECT_EQ(results["points"]["reference"]["gains"]["kp"], 4e6);
}

// Points answered from the archive, like everything else, do not depend on the thread count:
// the results documents of 1 and 2 threads agree but for timings.
TEST_F(TunerResumeTest, ArchiveAnswersAreTheSameOnOneAndTwoThreads) {
  const std::string job = write("quick.json", quick());
  ASSERT_EQ(run_feedtune("tune " + job + " -q --jobs 1 -o " + path("one.json")).exit_code, 0);
  ASSERT_EQ(run_feedtune("tune " + job + " -q --jobs 2 -o " + path("two.json")).exit_code, 0);
  const nlohmann::json one = read_json(path("one.json"));
  EXPECT_GT(one["archive_hits"].get<int>(), 0);
  int answered = 0;
  for (const auto& run : one["runs"]) {
    answered += run["answered"].get<int>();
    EXPECT_NE(run["message"], "FORCED_STOP") << run["role"];
  }
  EXPECT_EQ(answered, one["archive_hits"].get<int>());
  EXPECT_EQ(comparable(one), comparable(read_json(path("two.json"))));
}

// A population algorithm through the binary: `--algorithm nsga2` on the quick job runs one
// population run (24 evaluations: 8 members, the reference and 7 drawn, then 2 generations of
// 8), within the budget; an override that leaves too few evaluations for it is refused, naming the
// option, its value and the rule, with nothing written.
TEST_F(TunerJobTest, Nsga2RunsThroughTheBinary) {
  nlohmann::json job = quick();
  job["budget"]["evaluations"] = 24;
  const std::string file = write("job.json", job);
  const CommandResult r = run_feedtune("tune " + file + " -q --jobs 2 --algorithm nsga2 -o " + path("n.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json results = read_json(path("n.json"));
  EXPECT_EQ(results["job"]["search"]["algorithm"], "nsga2");
  ASSERT_GE(results["runs"].size(), 2u);
  EXPECT_EQ(results["runs"][1]["algorithm"], "nsga2");
  EXPECT_EQ(results["runs"][1]["role"], "population: 8 x 2 generations");
  // 24 points asked for (8 + 2 x 8): the reference gains and repeats (an offspring that neither
  // crossover nor mutation changed) answered from the archive, the rest simulated.
  const int simulated = results["runs"][1]["evaluations"].get<int>(), answered = results["runs"][1]["answered"].get<int>();
  EXPECT_EQ(simulated + answered, 24);
  EXPECT_GE(answered, 1) << "the reference gains, in the first population";
  EXPECT_LE(results["evaluations"].size(), 25u);
  EXPECT_FALSE(results["front"].empty());

  const auto before = testing::snapshot(dir_);
  const CommandResult bad =
      run_feedtune("tune " + file + " -q --algorithm nsga2 --evaluations 10 -o " + path("bad.json"));
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  for (const char* needle : {"--evaluations", "10", "nsga2", "2 populations"})
    EXPECT_NE(bad.output.find(needle), std::string::npos) << needle << " in " << bad.output;
  EXPECT_EQ(testing::snapshot(dir_), before) << "a file was created, changed or removed";
}

// A job that names no algorithm gets the hybrid (NSPSO on half the budget between BOBYQA anchors
// and gap runs) when its budget holds two NSPSO populations on that half (15 evaluations: 8 for
// the swarm), BOBYQA below; a --evaluations override decides again, and "hybrid" may be named
// in the file or on the command line.
TEST_F(TunerJobTest, TheDefaultAlgorithmIsTheHybridWhereTheBudgetHoldsIt) {
  nlohmann::json job = quick();
  job["search"].erase("algorithm");
  for (const int evaluations : {15, 120}) {
    job["budget"]["evaluations"] = evaluations;
    const TuningJob j = load_tuning_job(write("hybrid.json", job));
    EXPECT_EQ(j.search.algorithm, SearchAlgorithm::kNspso) << evaluations;
    EXPECT_EQ(j.search.population_share, kHybridPopulationShare) << evaluations;
    EXPECT_TRUE(j.search.algorithm_is_default);
  }
  job["budget"]["evaluations"] = 14;  // 7 for NSPSO, which needs 8: a population of 4, one generation
  EXPECT_EQ(load_tuning_job(write("small.json", job)).search.algorithm, SearchAlgorithm::kBobyqa);
  nlohmann::json no_search = job;
  no_search.erase("search");
  no_search["budget"]["evaluations"] = 40;
  EXPECT_EQ(load_tuning_job(write("bare.json", no_search)).search.algorithm, SearchAlgorithm::kNspso);

  nlohmann::json named = quick();
  named["search"]["algorithm"] = "hybrid";
  named["search"]["population_share"] = 0.7;
  const TuningJob h = load_tuning_job(write("named.json", named));
  EXPECT_EQ(h.search.algorithm, SearchAlgorithm::kNspso);
  EXPECT_EQ(h.search.population_share, 0.7);
  EXPECT_FALSE(h.search.algorithm_is_default);
  named["search"]["algorithm"] = "nspso";
  named["search"].erase("population_share");
  EXPECT_EQ(load_tuning_job(write("nspso.json", named)).search.population_share, 1.0);
  named["search"]["algorithm"] = "hybrid";
  named["budget"]["evaluations"] = 12;  // named, so refused rather than replaced
  EXPECT_NE(error_of(named).find("2 populations"), std::string::npos) << error_of(named);

  // Through the binary: the default at 40 evaluations runs anchors, the swarm and gap runs; at
  // --evaluations 10 it is BOBYQA, where an explicit hybrid is refused.
  job["budget"]["evaluations"] = 40;
  const std::string file = write("job.json", job);
  CommandResult r = run_feedtune("tune " + file + " -q --jobs 2 -o " + path("h.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  nlohmann::json results = read_json(path("h.json"));
  EXPECT_EQ(results["job"]["search"]["algorithm"], "nspso");
  EXPECT_EQ(results["job"]["search"]["population_share"], kHybridPopulationShare);
  std::set<std::string> algorithms;
  for (const auto& run : results["runs"]) algorithms.insert(run["algorithm"].get<std::string>());
  EXPECT_TRUE(algorithms.count("nspso") && algorithms.count("bobyqa")) << results["runs"].dump();
  r = run_feedtune("tune " + file + " -q --evaluations 10 -o " + path("b.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(read_json(path("b.json"))["job"]["search"]["algorithm"], "bobyqa");
  r = run_feedtune("tune " + file + " -q --algorithm hybrid --evaluations 10 -o " + path("x.json"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_FALSE(fs::exists(path("x.json")));
}

}  // namespace
}  // namespace feedtune
