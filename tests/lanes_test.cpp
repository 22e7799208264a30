// Lockstep lanes (core/lanes.h, sim/simulator.h simulate_lanes): a run gives the same bits in
// a lane beside others as alone, on every shipped scenario; a lane that diverges, stops early
// or ends sooner leaves its neighbours' numbers alone; batch and tune give the same results
// with lanes on and off; the lanes' maths is the C library's and gives the same bits on both
// instruction sets the kernels are built for.

#include "batch/engine.h"
#include "controller/registry.h"
#include "lanes/kernels.h"
#include "evaluator.h"
#include "io/results_json.h"
#include "io/scenario_json.h"
#include "io/study_json.h"
#include "sanitizer.h"
#include "sim/simulator.h"
#include "tune_json.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

namespace feedtune {
namespace {

const std::filesystem::path kSource = FEEDTUNE_SOURCE_DIR;

bool same_bits(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

/// Empty when the two summaries hold the same bits (the wall time aside), else what differs.
std::string difference(const SimulationSummary& a, const SimulationSummary& b) {
  if (a.status != b.status) return std::string("status ") + to_string(a.status) + " vs " + to_string(b.status);
  if (a.reason != b.reason) return "reason '" + a.reason + "' vs '" + b.reason + "'";
  if (!same_bits(a.end_time_s, b.end_time_s)) return "end time";
  if (a.interrupted != b.interrupted) return "interrupted";
  const std::string ma = metrics_to_json(a.metrics).dump(), mb = metrics_to_json(b.metrics).dump();
  if (ma != mb) return "metrics " + ma.substr(0, 300) + " vs " + mb.substr(0, 300);
  if (a.log.columns != b.log.columns) return "log columns";
  if (a.log.values.size() != b.log.values.size()) return "log length";
  if (!a.log.values.empty() &&
      std::memcmp(a.log.values.data(), b.log.values.data(), a.log.values.size() * sizeof(double)) != 0) {
    return "log values";
  }
  return {};
}

/// `function` lane by lane on the kernels' instruction set `isa` (false: the CPU lacks it).
bool maths(const std::string& isa, LaneFunction function, const LaneValues& x, const LaneValues& y,
           LaneValues& out) {
  return lane_maths(isa, function, x, y, out);
}
LaneValues all(double x) {
  LaneValues v;
  v.fill(x);
  return v;
}
double one(LaneFunction function, double x, double y = 0.0) {
  LaneValues out;
  maths("baseline", function, all(x), all(y), out);
  return out[0];
}

TEST(LanesTest, TanhIsExactlyOneFromTwenty) {
  // The saturated shortcut of the lanes' tanh relies on it: a lane's value must not depend on
  // whether its neighbours are saturated, and must be std::tanh's.
  for (double x = 20.0; x < 1e300; x *= 1.0 + 1.0 / 64.0) {
    for (double s : {x, -x}) {
      LaneValues mixed = {s, 0.3, -25.0, 1e-3}, out;
      for (const char* isa : {"baseline", "avx2"}) {
        if (!maths(isa, LaneFunction::kTanh, mixed, mixed, out)) continue;
        ASSERT_EQ(out[0], std::copysign(1.0, s)) << s << " " << isa;
        ASSERT_EQ(std::tanh(s), std::copysign(1.0, s)) << s;
        ASSERT_TRUE(same_bits(out[1], one(LaneFunction::kTanh, 0.3)));
      }
    }
  }
}

TEST(LanesTest, BothInstructionSetsGiveTheSameBits) {
  // The kernels run on AVX2 where the CPU has it and on the baseline elsewhere: no FMA and
  // no contraction in either, so the same arguments give the same bits.
  std::mt19937_64 engine(11);
  std::uniform_real_distribution<double> exponent10(-12.0, 3.0), power(0.05, 1.0), any(-30.0, 30.0);
  LaneValues x, y, base, wide;
  if (!maths("avx2", LaneFunction::kPow, all(1.0), all(1.0), wide)) GTEST_SKIP() << "no AVX2 here";
  for (int i = 0; i < 20000; ++i) {
    for (std::size_t l = 0; l < kMaxLanes; ++l) {
      x[l] = std::pow(10.0, exponent10(engine)) * (l % 2 ? -1.0 : 1.0);
      y[l] = power(engine);
    }
    for (LaneFunction f : {LaneFunction::kSignedPower, LaneFunction::kSign}) {
      maths("baseline", f, x, y, base);
      maths("avx2", f, x, y, wide);
      for (std::size_t l = 0; l < kMaxLanes; ++l) ASSERT_TRUE(same_bits(base[l], wide[l])) << x[l] << " " << y[l];
    }
    for (std::size_t l = 0; l < kMaxLanes; ++l) x[l] = any(engine);
    maths("baseline", LaneFunction::kTanh, x, y, base);
    maths("avx2", LaneFunction::kTanh, x, y, wide);
    for (std::size_t l = 0; l < kMaxLanes; ++l) ASSERT_TRUE(same_bits(base[l], wide[l])) << x[l];
  }
  EXPECT_TRUE(lane_instruction_set() == "avx2" || lane_instruction_set() == "baseline");
}

TEST(LanesTest, TheMathsIsTheCLibrarysBitForBit) {
  // tanh and pow are the C library's lane by lane (lanes.h), so the lanes keep the scalar
  // engine's bits; the saturated tanh shortcut and sgn give the same values.
  std::mt19937_64 engine(7);
  std::uniform_real_distribution<double> exponent10(-12.0, 3.0), power(0.5, 1.0), tanh_arg(-25.0, 25.0);
  for (int i = 0; i < 100000; ++i) {
    const double x = std::pow(10.0, exponent10(engine)), y = power(engine), z = tanh_arg(engine);
    ASSERT_TRUE(same_bits(one(LaneFunction::kPow, x, y), std::pow(x, y))) << x << " " << y;
    ASSERT_TRUE(same_bits(one(LaneFunction::kSignedPower, -x, y), signed_power(-x, y))) << x << " " << y;
    ASSERT_TRUE(same_bits(one(LaneFunction::kTanh, z), std::tanh(z))) << z;
    ASSERT_TRUE(same_bits(one(LaneFunction::kSign, z), sign(z))) << z;
  }
  EXPECT_EQ(one(LaneFunction::kPow, 0.0, 0.9), 0.0);
  EXPECT_EQ(one(LaneFunction::kSign, -0.0), 0.0);
}

/// A scenario's run of one controller, owned with its scenario.
struct ShippedRun {
  std::string label;
  std::shared_ptr<const Scenario> scenario;
  std::size_t controller = 0;
  SimulationOptions options;
  LaneRun lane() const {
    return {scenario->truth.get(), &scenario->disturbances, scenario->trajectory.get(),
            scenario->controllers[controller].controller.get(), &options, nullptr};
  }
};

std::vector<ShippedRun> shipped_runs() {
  std::vector<ShippedRun> runs;
  for (const char* folder : {"scenarios", "scenarios/gantry"}) {
    std::vector<std::filesystem::path> files;
    for (const auto& entry : std::filesystem::directory_iterator(kSource / folder)) {
      if (entry.path().extension() == ".json") files.push_back(entry.path());
    }
    std::sort(files.begin(), files.end());
    for (const std::filesystem::path& file : files) {
      const auto scenario = std::make_shared<const Scenario>(load_scenario(file.string()));
      for (std::size_t c = 0; c < scenario->controllers.size(); ++c) {
        ShippedRun run{file.filename().string() + " " + scenario->controllers[c].name, scenario, c,
                       scenario->options};
        // Under the sanitizers the first half second: the same code, a shorter run.
        if (testing::kSanitized) {
          const double whole = run.options.duration_s > 0.0 ? run.options.duration_s
                                                            : scenario->trajectory->duration();
          run.options.duration_s = std::min(whole, 0.5);
        }
        runs.push_back(std::move(run));
      }
    }
  }
  return runs;
}

TEST(LockstepTest, EveryShippedScenarioGivesTheSameBitsInALaneAsAlone) {
  const std::vector<ShippedRun> runs = shipped_runs();
  ASSERT_GE(runs.size(), 20u);
  std::vector<SimulationSummary> alone;
  for (const ShippedRun& r : runs) {
    const LaneRun lane = r.lane();
    alone.push_back(simulate(*lane.truth, *lane.disturbances, *lane.trajectory, *lane.controller,
                             *lane.options));
  }
  // Compatible runs in groups of up to kMaxLanes, taken from the end of the list so that a
  // group mixes scenario files, trajectories, plants and sensors.
  std::vector<bool> done(runs.size(), false);
  std::size_t compared = 0, shared = 0;
  for (std::size_t first = runs.size(); first-- > 0;) {
    if (done[first]) continue;
    std::vector<std::size_t> group = {first};
    for (std::size_t j = first; j-- > 0 && group.size() < kMaxLanes;) {
      if (!done[j] && lane_compatible(runs[first].lane(), runs[j].lane())) group.push_back(j);
    }
    std::vector<LaneRun> lanes;
    for (std::size_t i : group) {
      lanes.push_back(runs[i].lane());
      done[i] = true;
    }
    const std::vector<SimulationSummary> together = simulate_lanes(lanes);
    for (std::size_t l = 0; l < group.size(); ++l) {
      EXPECT_EQ(difference(together[l], alone[group[l]]), "")
          << runs[group[l]].label << " in lane " << l << " of " << group.size();
      ++compared;
      if (group.size() > 1) ++shared;
    }
  }
  EXPECT_EQ(compared, runs.size());
  EXPECT_GE(shared, runs.size() / 2) << "most runs must share a group for the test to mean anything";
}

/// The built-in butterfly scenario of scenarios/default.json with its first controller
/// replaced by `type` at `gains` (empty: the defaults).
struct LaneCase {
  Scenario scenario;
  ControllerPtr controller;
  SimulationOptions options;
  LaneRun lane() const {
    return {scenario.truth.get(), &scenario.disturbances, scenario.trajectory.get(), controller.get(),
            &options, nullptr};
  }
  SimulationSummary alone() const {
    return simulate(*scenario.truth, scenario.disturbances, *scenario.trajectory, *controller, options);
  }
};

LaneCase lane_case(const std::string& type, const std::vector<std::pair<std::string, double>>& gains) {
  LaneCase c{load_scenario((kSource / "scenarios/paper000_butterfly_realistic.json").string()), nullptr, {}};
  GainVector g(controller_gain_specs(type));
  for (const auto& [name, value] : gains) g.set(name, value);
  c.controller = make_controller(type, g, c.scenario.nominal->channel_models(),
                                 c.scenario.options.sample_time_s);
  c.options = c.scenario.options;
  c.options.duration_s = testing::kSanitized ? 0.3 : 1.5;
  return c;
}

TEST(LockstepTest, ALaneThatDivergesStopsOrEndsEarlyLeavesItsNeighboursUnchanged) {
  std::vector<LaneCase> cases;
  cases.push_back(lane_case("pd", {}));
  // Derivative gain far past the sampled loop's stability (kd Ts / m = 11 > 2): the state grows
  // to infinity and NaN with no bound (tracking error, force limit) to stop it first.
  cases.push_back(lane_case("pd", {{"kd", 1.0e7}}));
  cases.back().options.abort.max_tracking_error_m = std::numeric_limits<double>::infinity();
  cases.back().options.actuator.force_limit_n = std::numeric_limits<double>::infinity();
  // A tracking bound the reference's first millimetres cross.
  cases.push_back(lane_case("pd", {{"kp", 1.0e4}}));
  cases.back().options.abort.max_tracking_error_m = 1e-5;
  // A shorter run, another seed.
  cases.push_back(lane_case("pd", {{"kp", 2.0e6}}));
  cases.back().options.duration_s *= 0.5;
  cases.back().options.seed = 99;
  std::vector<LaneRun> lanes;
  for (const LaneCase& c : cases) lanes.push_back(c.lane());
  const std::vector<SimulationSummary> together = simulate_lanes(lanes);
  for (std::size_t l = 0; l < cases.size(); ++l) {
    EXPECT_EQ(difference(together[l], cases[l].alone()), "") << "lane " << l;
  }
  EXPECT_EQ(together[0].status, RunStatus::kCompleted);
  EXPECT_EQ(together[1].status, RunStatus::kDiverged) << together[1].reason;
  EXPECT_EQ(together[2].status, RunStatus::kOutOfBounds) << together[2].reason;
  EXPECT_EQ(together[3].status, RunStatus::kCompleted);
  EXPECT_LT(together[3].end_time_s, together[0].end_time_s);
  EXPECT_LT(together[1].end_time_s, together[3].end_time_s);
}

TEST(LockstepTest, TheProposedLawAndItsBaselineShareLanes) {
  // One controller class serves both variants: a group may mix them, each keeping its law.
  std::vector<LaneCase> cases = {lane_case("artsm", {}), lane_case("so_rtsm", {}),
                                 lane_case("artsm", {{"beta", 0.5}})};
  std::vector<LaneRun> lanes;
  for (const LaneCase& c : cases) lanes.push_back(c.lane());
  const std::vector<SimulationSummary> together = simulate_lanes(lanes);
  for (std::size_t l = 0; l < cases.size(); ++l) {
    EXPECT_EQ(difference(together[l], cases[l].alone()), "") << "lane " << l;
  }
  EXPECT_NE(together[0].metrics.axes[0].tracking.rms, together[1].metrics.axes[0].tracking.rms);
}

TEST(LockstepTest, RunsOfDifferentTypesCannotShareAGroup) {
  const LaneCase pd = lane_case("pd", {}), artsm = lane_case("artsm", {});
  EXPECT_FALSE(lane_compatible(pd.lane(), artsm.lane()));
  const std::vector<LaneRun> lanes = {pd.lane(), artsm.lane()};
  EXPECT_THROW(simulate_lanes(lanes), std::invalid_argument);
  EXPECT_THROW(simulate_lanes({}), std::invalid_argument);
}

TEST(LockstepTest, LaneGroupsAreEvenAndNeverMixTypes) {
  Study study = load_study((kSource / "scenarios/studies/baseline_matrix.json").string());
  std::vector<int> pending;
  for (const BatchJob& job : study.jobs) pending.push_back(job.index);
  const std::vector<std::vector<int>> groups = lane_groups(study.jobs, pending, 4, 2);
  std::vector<int> seen;
  for (const std::vector<int>& g : groups) {
    EXPECT_GE(g.size(), 1u);
    EXPECT_LE(g.size(), kMaxLanes);
    const BatchJob& head = study.jobs[static_cast<std::size_t>(g.front())];
    for (int i : g) {
      seen.push_back(i);
      EXPECT_EQ(study.jobs[static_cast<std::size_t>(i)].scenario.controllers.front().controller->type(),
                head.scenario.controllers.front().controller->type());
    }
  }
  std::sort(seen.begin(), seen.end());
  EXPECT_EQ(seen, pending);
  // 9 compatible jobs on 2 threads: 3 groups of 3, not 4 + 4 + 1.
  std::vector<BatchJob> nine;
  for (const BatchJob& job : study.jobs) {
    if (job.scenario.controllers.front().controller->type() == "pd" && nine.size() < 9) {
      nine.push_back(job);
      nine.back().index = static_cast<int>(nine.size()) - 1;
    }
  }
  ASSERT_EQ(nine.size(), 9u);
  const std::vector<std::vector<int>> even = lane_groups(nine, {0, 1, 2, 3, 4, 5, 6, 7, 8}, 4, 2);
  ASSERT_EQ(even.size(), 3u);
  for (const std::vector<int>& g : even) EXPECT_EQ(g.size(), 3u);
  EXPECT_EQ(lane_groups(nine, {0, 1, 2, 3, 4, 5, 6, 7, 8}, 1, 2).size(), 9u);
}

TEST(LockstepTest, ABatchGivesTheSameResultsWithLanesOnAndOff) {
  Study study = load_study((kSource / "scenarios/studies/baseline_matrix.json").string());
  if (testing::kSanitized) {
    for (BatchJob& job : study.jobs) job.scenario.options.duration_s = 0.3;
  }
  const auto run = [&](int lanes) {
    std::vector<JobResult> results(study.jobs.size());
    BatchOptions options;
    options.threads = 2;
    options.lanes = lanes;
    options.on_finished = [&](const JobResult& r) { results[static_cast<std::size_t>(r.index)] = r; };
    const BatchSummary summary = run_batch(study.jobs, {}, options);
    EXPECT_EQ(summary.finished, static_cast<int>(study.jobs.size()));
    return results;
  };
  const std::vector<JobResult> on = run(4), off = run(1);
  for (std::size_t i = 0; i < study.jobs.size(); ++i) {
    EXPECT_EQ(on[i].failed, off[i].failed) << i;
    EXPECT_EQ(difference(on[i].summary, off[i].summary), "") << "job " << i;
  }
}

TEST(LockstepTest, TuningEvaluationsAreTheSameWithLanesOnAndOff) {
  TuningJob job = load_tuning_job((kSource / "scenarios/tune/realistic_set.json").string());
  if (testing::kSanitized) {
    for (BatchJob& j : job.scenario_set.jobs) j.scenario.options.duration_s = 0.2;
  }
  const Evaluator on(job, static_cast<int>(kMaxLanes)), off(job, 1);
  std::vector<double> x(static_cast<std::size_t>(job.free_gains.size()), 0.5);
  for (int i = 0; i < 2; ++i) {
    const std::optional<Evaluation> a = on.evaluate(x, 2, nullptr), b = off.evaluate(x, 2, nullptr);
    ASSERT_TRUE(a && b);
    EXPECT_EQ(a->status, b->status);
    EXPECT_EQ(a->reason, b->reason);
    ASSERT_EQ(a->objectives.size(), b->objectives.size());
    for (std::size_t k = 0; k < a->objectives.size(); ++k) {
      EXPECT_TRUE(same_bits(a->objectives[k], b->objectives[k])) << k;
    }
    for (std::size_t k = 0; k < a->constraints.size(); ++k) {
      EXPECT_TRUE(same_bits(a->constraints[k], b->constraints[k])) << k;
    }
    std::fill(x.begin(), x.end(), 0.3);
  }
}

}  // namespace
}  // namespace feedtune
