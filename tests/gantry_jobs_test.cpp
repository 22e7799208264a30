// The gantry through batch and tune: the shipped study gantry_matrix is the same at one and two
// threads, the shipped job gantry_gismc (shortened) resumes after SIGKILL with the same front,
// PD with learning on the gantry learns and stays bounded over 30 trials, and the learning
// law's gain and Q-filter cutoff are tuned as free parameters (refused without trials).

#include "cli_support.h"
#include "core/input_error.h"
#include "evaluator.h"
#include "io/scenario_json.h"
#include "sim/scenario.h"
#include "tune_json.h"
#include "tuner.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <thread>

namespace feedtune {
namespace {

namespace fs = std::filesystem;
using testing::CommandResult;
using testing::count_lines;
using testing::read_json;
using testing::run_feedtune;
using testing::snapshot;
using testing::start_feedtune;

const std::string kSource = FEEDTUNE_SOURCE_DIR;
const std::string kStudy = kSource + "/scenarios/studies/gantry_matrix.json";
const std::string kJob = kSource + "/scenarios/tune/gantry_gismc.json";

class GantryJobsTest : public testing::ScratchDirTest {
 protected:
  GantryJobsTest() : ScratchDirTest("feedtune_gantry_jobs_") {}
  nlohmann::json job() const { return read_json(kJob); }
  /// Loads a job and returns the InputError's message ("" if it loaded).
  std::string error_of(const nlohmann::json& j) const {
    try {
      load_tuning_job(write("job.json", j));
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
};

// The batch results without the fields that depend on time or load.
std::string comparable_batch(nlohmann::json j) {
  j.erase("context");
  for (auto& r : j["jobs"]) {
    if (!r.is_null()) r.erase("wall_time_s");
  }
  return j.dump();
}

double worst_rms_error_um(const RunMetrics& m) {
  double worst = 0.0;
  for (const AxisMetrics& a : m.axes) worst = std::max(worst, a.tracking.rms * 1e6);
  return worst;
}

TEST_F(GantryJobsTest, MatrixStudyIsTheSameAtOneAndTwoThreads) {
  const CommandResult one = run_feedtune("batch " + kStudy + " -q --jobs 1 -o " + path("one.json"));
  ASSERT_EQ(one.exit_code, 0) << one.output;
  const CommandResult two = run_feedtune("batch " + kStudy + " -q --jobs 2 -o " + path("two.json"));
  ASSERT_EQ(two.exit_code, 0) << two.output;
  const nlohmann::json a = read_json(path("one.json"));
  EXPECT_EQ(comparable_batch(a), comparable_batch(read_json(path("two.json"))));

  // What the study promises: 5 controllers x 4 trajectories x 2 disturbance sets, each job
  // completed over its 3 learning trials on the gantry's carriages.
  EXPECT_EQ(a.at("complete"), true);
  ASSERT_EQ(a.at("jobs").size(), 40u);
  std::map<std::string, int> per_controller;
  // Last-trial RMS contour error of pd_learning and pd, per (disturbance, trajectory) cell.
  std::map<std::string, std::map<std::string, double>> contour;
  for (const auto& j : a.at("jobs")) {
    EXPECT_EQ(j.at("status"), "completed") << j.at("labels");
    ASSERT_EQ(j.at("trials").size(), 3u) << j.at("labels");
    EXPECT_EQ(j.at("metrics").at("axes").at(1).at("axis"), "x2");
    const std::string controller = j.at("labels").at("controllers");
    ++per_controller[controller];
    const std::string cell = j.at("labels").at("disturbances").get<std::string>() + " " +
                             j.at("labels").at("trajectories").get<std::string>();
    contour[cell][controller] = j.at("metrics").at("contour").at("rms_contour_error_um");
  }
  for (const char* c : {"pd_learning", "pd", "C1", "C2", "C3"})
    EXPECT_EQ(per_controller[c], 8) << c;
  // The learning law is what separates the two PDs: with it, the last trial's contour error
  // is below the PD without it in every cell.
  ASSERT_EQ(contour.size(), 8u);
  for (const auto& [cell, by] : contour) EXPECT_LT(by.at("pd_learning"), by.at("pd")) << cell;
}

// A 0.5 s circle with 30 trials of PD + feedforward on the gantry, encoder quantisation and
// noise: the standard law (phase lead, Q filter) or the printed one.
Scenario pd_learning_scenario(const std::string& law) {
  const nlohmann::json doc = {
      {"name", "pd_learning_30"},
      {"plant", {{"model", "gantry"}, {"force_constant_n_per_v", 30.0}}},
      {"trajectory",
       {{"kind", "circle"},
        {"radius_m", 0.02},
        {"frequency_hz", 1.0},
        {"duration_s", 0.5},
        {"ramp_in_s", 0.25}}},
      {"sample_time_s", 5e-5},
      {"substeps", 2},
      {"trials", 30},
      {"learning", {{"law", law}}},
      {"sensor", {{"kind", "realistic"}, {"encoder_resolution_m", 5e-7}, {"noise_std_m", 1e-7}}},
      {"actuator", {{"force_limit_n", 300.0}}},
      {"disturbances",
       {{{"kind", "constant"}, {"force_n", 10.0}, {"axes", {0}}},
        {{"kind", "constant"}, {"force_n", -10.0}, {"axes", {1}}},
        {{"kind", "sinusoid"}, {"amplitude_n", 5.0}, {"frequency_hz", 3.0}}}},
      {"controllers", {{{"name", "pd"}, {"type", "pd"}, {"gains", {{"kp", 8e5}, {"kd", 4e3}}}}}}};
  return parse_scenario(doc, "pd_learning_30.json", ".");
}

TEST(GantryPdLearning, ErrorFallsOverTrialsAndStaysBoundedOverThirtyWithTheQFilter) {
  const Scenario s = pd_learning_scenario("standard");
  const ScenarioRun run = run_controller(s, s.controllers.front());
  ASSERT_EQ(run.trials.size(), 30u);
  std::vector<double> e;
  for (const SimulationSummary& t : run.trials) {
    ASSERT_EQ(t.status, RunStatus::kCompleted) << t.reason;
    e.push_back(worst_rms_error_um(t.metrics));
  }
  // Falls: the repeating error (feedforward mismatch of the coupled carriages, the constant and
  // sinusoidal loads) is learned within two updates; measured 12.3 um -> 0.35 um at trial 3
  // (a factor 36), so a factor 10 leaves a threefold margin.
  constexpr double kFallFactor = 0.1;
  EXPECT_LT(e[2], kFallFactor * e[0]) << e[0] << " -> " << e[2];
  // Bounded: what remains is encoder noise and quantisation, which the Q filter keeps from
  // being learned, so trials 11..30 stay at the level of trials 4..10 (measured: worst 0.44 um
  // against 0.30 um, ratio 1.5; the printed law, below, grows instead).
  constexpr double kDriftFactor = 2.0;
  const double early = *std::max_element(e.begin() + 3, e.begin() + 10);
  const double late = *std::max_element(e.begin() + 10, e.end());
  std::printf("PD with learning: %.3g um -> %.3g um at trial 3; worst of trials 4-10 %.3g um, of "
              "11-30 %.3g um\n",
              e[0], e[2], early, late);
  EXPECT_LT(late, kDriftFactor * early) << early << " then " << late;
  EXPECT_LT(late, kFallFactor * e[0]);
}

TEST(GantryPdLearning, WithoutTheQFilterThePrintedLawDriftsAway) {
  // The witness that the bound above can fail: the printed law feeds the error back without
  // phase lead or Q filter, and on the gantry it grows past the first trial's (measured
  // 12.3 um -> 1250 um at trial 30).
  const Scenario s = pd_learning_scenario("as_published");
  const ScenarioRun run = run_controller(s, s.controllers.front());
  ASSERT_FALSE(run.trials.empty());
  EXPECT_GT(worst_rms_error_um(run.trials.back().metrics),
            worst_rms_error_um(run.trials.front().metrics));
}

// A small job that tunes PD's kp and both learning parameters on one short gantry circle.
nlohmann::json learning_job() {
  return {{"name", "gantry_pd_learning"},
          {"controller", {{"type", "pd"}, {"gains", {{"kp", 8e5}, {"kd", 4e3}}}}},
          {"free_gains",
           {{{"name", "kp"}, {"lower", 2e5}, {"upper", 3e6}},
            {{"name", "learning_gain"}, {"lower", 0.0}, {"upper", 1.5}},
            {{"name", "learning_q_cutoff_hz"}, {"lower", 5.0}, {"upper", 200.0}}}},
          {"scenario_set",
           {{"base",
             {{"plant", {{"model", "gantry"}}},
              {"sample_time_s", 5e-5},
              {"substeps", 2},
              {"trials", 3},
              {"learning", {{"gain", 0.5}, {"q_cutoff_hz", 20.0}}},
              {"trajectory", {{"kind", "circle"}, {"duration_s", 0.4}, {"ramp_in_s", 0.25}}},
              {"sensor", {{"kind", "realistic"}, {"encoder_resolution_m", 5e-7}}},
              {"disturbances", {{{"kind", "constant"}, {"force_n", 10.0}}}}}}}},
          {"trials", "last"},
          {"objectives",
           {{{"metric", "rms_contour_error_um"}, {"scale", "log"}}, {{"metric", "energy_net_j"}}}},
          {"budget", {{"evaluations", 16}}},
          {"search", {{"algorithm", "bobyqa"}, {"front_points", 2}}},
          {"seed", 1}};
}

TEST_F(GantryJobsTest, LearningParametersAreDeclaredAndAppliedLikeGains) {
  const TuningJob j = load_tuning_job(write("job.json", learning_job()));
  ASSERT_EQ(j.free_gains.size(), 3);
  ASSERT_EQ(j.free_learning.size(), 3u);
  EXPECT_FALSE(j.free_learning[0].has_value());
  EXPECT_EQ(j.free_learning[1], LearningParameter::kGain);
  EXPECT_EQ(j.free_learning[2], LearningParameter::kQCutoffHz);
  // The reference values are the set's; the cutoff keeps its log scale.
  EXPECT_EQ(j.free_gains.specs()[1].default_value, 0.5);
  EXPECT_EQ(j.free_gains.specs()[2].default_value, 20.0);
  EXPECT_EQ(j.free_gains.specs()[2].scale, GainScale::kLog);
  // By name alone: the admissible ranges (gain [0, 2]; cutoff up to 90% of the 10 kHz Nyquist
  // frequency of the set's 20 kHz sampling).
  nlohmann::json by_name = learning_job();
  by_name["free_gains"][1] = "learning_gain";
  by_name["free_gains"][2] = "learning_q_cutoff_hz";
  const TuningJob named = load_tuning_job(write("named.json", by_name));
  EXPECT_EQ(named.free_gains.specs()[1].lower, 0.0);
  EXPECT_EQ(named.free_gains.specs()[1].upper, 2.0);
  EXPECT_EQ(named.free_gains.specs()[2].lower, 0.1);
  EXPECT_DOUBLE_EQ(named.free_gains.specs()[2].upper, 9000.0);
  const Evaluator evaluator(j);
  // The controller's gains never see the learning parameters.
  EXPECT_EQ(evaluator.gains_at(evaluator.reference_x()).size(), j.reference_gains.size());
  // Applied to the scenarios: a zero learning gain leaves every trial the same as the first,
  // so the last trial's error is the unlearned one, well above the reference's (gain 0.5).
  std::vector<double> x = evaluator.reference_x();
  const LearningOptions at_reference = evaluator.learning_at(x, LearningOptions{});
  EXPECT_EQ(at_reference.gain, 0.5);
  EXPECT_EQ(at_reference.q_cutoff_hz, 20.0);
  const std::optional<Evaluation> learned = evaluator.evaluate(x, 1, nullptr);
  x[1] = 0.0;
  EXPECT_EQ(evaluator.learning_at(x, LearningOptions{}).gain, 0.0);
  const std::optional<Evaluation> unlearned = evaluator.evaluate(x, 1, nullptr);
  ASSERT_TRUE(learned && unlearned);
  ASSERT_TRUE(learned->feasible && unlearned->feasible) << learned->reason << unlearned->reason;
  // Measured: two updates at gain 0.5 take the contour error from 15.0 um to 3.7 um.
  constexpr double kLearnedFactor = 0.5;
  EXPECT_LT(learned->objectives[0], kLearnedFactor * unlearned->objectives[0]);
}

TEST_F(GantryJobsTest, LearningParametersAreTunedAndReported) {
  const std::string file = write("job.json", learning_job());
  const CommandResult r = run_feedtune("tune " + file + " -q --jobs 2 -o " + path("t.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json t = read_json(path("t.json"));
  EXPECT_EQ(t.at("job").at("trials"), "last");
  // Listed with their bounds and reference values beside the controller's gain.
  const auto& free = t.at("job").at("free_gains");
  ASSERT_EQ(free.size(), 3u);
  EXPECT_EQ(free[1].at("name"), "learning_gain");
  EXPECT_EQ(free[1].at("lower"), 0.0);
  EXPECT_EQ(free[1].at("upper"), 1.5);
  EXPECT_EQ(free[1].at("reference"), 0.5);
  EXPECT_EQ(free[2].at("name"), "learning_q_cutoff_hz");
  EXPECT_EQ(free[2].at("unit"), "Hz");
  // The archive holds them, and the search moved them off the reference.
  std::set<double> gains, cutoffs;
  for (const auto& e : t.at("evaluations")) {
    gains.insert(e.at("gains").at("learning_gain").get<double>());
    cutoffs.insert(e.at("gains").at("learning_q_cutoff_hz").get<double>());
  }
  EXPECT_GT(gains.size(), 2u);
  EXPECT_GT(cutoffs.size(), 2u);
  const auto& best = t.at("points").at("most_accurate");
  ASSERT_FALSE(best.is_null());
  const auto& best_eval = t.at("evaluations").at(best.at("evaluation").get<std::size_t>());
  EXPECT_NE(best_eval.at("gains").at("learning_gain"), 0.5);
  EXPECT_LE(best.at("objectives")[0].get<double>(),
            t.at("points").at("reference").at("objectives")[0].get<double>());
  // A point carries them as a scenario's learning block; its controller gains do not.
  EXPECT_EQ(best.at("learning").at("gain"), best_eval.at("gains").at("learning_gain"));
  EXPECT_FALSE(best.at("gains").contains("learning_gain"));
  // The chosen-points scenario learns with the knee's and runs as it is.
  const std::string points = path(t.at("points_scenario_file").get<std::string>());
  const nlohmann::json doc = read_json(points);
  const auto& knee = t.at("points").at("knee");
  ASSERT_FALSE(knee.is_null());
  EXPECT_EQ(doc.at("learning").at("q_cutoff_hz"), knee.at("learning").at("q_cutoff_hz"));
  const CommandResult sim = run_feedtune("simulate " + points + " -q -o " + path("sim.json"));
  EXPECT_EQ(sim.exit_code, 0) << sim.output;
}

TEST_F(GantryJobsTest, LearningParametersWithoutTrialsAreRefused) {
  struct Case {
    std::function<void(nlohmann::json&)> mutate;
    std::string pointer, words;
  };
  const std::vector<Case> cases = {
      // No learning trials in the set: nothing to tune between them.
      {[](nlohmann::json& j) { j["scenario_set"]["base"]["trials"] = 1; }, "/free_gains/1",
       "runs 1 trial"},
      {[](nlohmann::json& j) { j["scenario_set"]["base"].erase("trials"); }, "/free_gains/1",
       "\"trials\": N > 1"},
      // One scenario of the set without trials is enough to refuse.
      {[](nlohmann::json& j) {
         j["scenario_set"]["plants"] = {{{"name", "learning"}},
                                        {{"name", "single"}, {"trials", 1}}};
       },
       "/free_gains/1", "scenario 1 of the set"},
      // One reference value for the whole set.
      {[](nlohmann::json& j) {
         j["scenario_set"]["plants"] = {{{"name", "a"}},
                                        {{"name", "b"}, {"learning", {{"gain", 0.8}}}}};
       },
       "/free_gains/1", "different values"},
      // The printed law has no Q filter to tune.
      {[](nlohmann::json& j) { j["scenario_set"]["base"]["learning"]["law"] = "as_published"; },
       "/free_gains/2", "no Q filter"},
      // Bounds inside the admissible range: gain <= 2, cutoff below 90% of Nyquist (9 kHz).
      {[](nlohmann::json& j) { j["free_gains"][1]["upper"] = 3.0; }, "/free_gains/1/lower",
       "admissible range"},
      {[](nlohmann::json& j) { j["free_gains"][2]["upper"] = 9500.0; }, "/free_gains/2/lower",
       "admissible range"},
      {[](nlohmann::json& j) { j["free_gains"][1]["name"] = "learning_rate"; },
       "/free_gains/1/name", "learning_q_cutoff_hz"},
      {[](nlohmann::json& j) { j["free_gains"][0] = "learning_gain_x"; }, "/free_gains/0",
       "learning_gain"},
  };
  for (const Case& c : cases) {
    nlohmann::json j = learning_job();
    c.mutate(j);
    const std::string message = error_of(j);
    EXPECT_NE(message.find("job.json"), std::string::npos) << message;
    EXPECT_NE(message.find(c.pointer), std::string::npos) << c.pointer << ": " << message;
    EXPECT_NE(message.find(c.words), std::string::npos) << c.words << ": " << message;
  }
  // Through the binary: exit 2, one line naming the file, pointer, value and rule, and every
  // file as it was.
  nlohmann::json bad = learning_job();
  bad["scenario_set"]["base"]["trials"] = 1;
  const std::string file = write("bad.json", bad);
  const auto before = snapshot(dir_);
  const CommandResult r = run_feedtune("tune " + file + " -q -o " + path("out.json"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("feedtune: error:"), std::string::npos) << r.output;
  for (const char* words : {"bad.json", "/free_gains/1", "learning_gain", "runs 1 trial"})
    EXPECT_NE(r.output.find(words), std::string::npos) << words << ": " << r.output;
  EXPECT_EQ(snapshot(dir_), before);
}

class GantryTuneResumeTest : public GantryJobsTest {
 protected:
  /// The shipped job, shortened: 24 evaluations of the three-scenario set over a 0.5 s
  /// circle (about 0.1 s each at 2 threads), so it can be stopped part-way.
  std::string job_file() const {
    nlohmann::json j = job();
    j["budget"]["evaluations"] = 24;
    j["scenario_set"]["base"]["trajectory"]["duration_s"] = 0.5;
    return write("short.json", j);
  }
  static std::string comparable(nlohmann::json j) {
    for (const char* key :
         {"context", "wall_time_s", "evaluations_per_s", "mean_evaluation_s", "replayed_count"})
      j.erase(key);
    for (auto& e : j["evaluations"]) e.erase("wall_time_s");
    j.erase("points_scenario_file");
    return j.dump();
  }
};

TEST_F(GantryTuneResumeTest, SigkillThenResumeEqualsUninterruptedRun) {
  const std::string file = job_file();
  const CommandResult full = run_feedtune("tune " + file + " -q --jobs 2 -o " + path("full.json"));
  ASSERT_EQ(full.exit_code, 0) << full.output;

  const std::string out = path("killed.json");
  const pid_t pid = start_feedtune({"tune", file, "-q", "--jobs", "2", "-o", out});
  const std::string checkpoint = out + ".checkpoint.jsonl";
  // Part-way: the header and 8 of the 25 evaluations (no time limit: the loop only waits).
  constexpr int kKillAfterLines = 9;
  while (count_lines(checkpoint) < kKillAfterLines) {
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, WNOHANG), 0) << "the job ended before it could be killed";
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the job finished before it could be killed";
  EXPECT_FALSE(fs::exists(out)) << "no results file before the job ends";

  const CommandResult resumed = run_feedtune("tune " + file + " --resume --jobs 2 -o " + out);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("from the checkpoint"), std::string::npos) << resumed.output;
  const nlohmann::json a = read_json(out), b = read_json(path("full.json"));
  EXPECT_EQ(a.at("front"), b.at("front"));
  EXPECT_EQ(comparable(a), comparable(b));
  EXPECT_FALSE(fs::exists(checkpoint)) << "removed once complete";
}

}  // namespace
}  // namespace feedtune
