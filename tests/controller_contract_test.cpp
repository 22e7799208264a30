// One contract every (plant, controller) pair passes: every registered controller on the feed
// drive's axes and on the gantry's carriages. And the feed drive's autodiff Jacobian.

#include "controller/registry.h"
#include "core/input_error.h"
#include "io/scenario_json.h"
#include "plant/feed_drive.h"
#include "plant/feed_drive_plant.h"
#include "plant/gantry_plant.h"
#include "sim/simulator.h"

#include "test_support.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <tuple>

namespace feedtune {
namespace {

constexpr double kTs = 5e-5;

// A reference that stays at one point: the machine at rest must stay at rest.
class StationaryPoint final : public Trajectory {
 public:
  std::string_view name() const override { return "stationary"; }
  double duration() const override { return 0.5; }
  PathSample evaluate(double) const override {
    PathSample s;
    s.position = Eigen::Vector2d(0.01, -0.02);
    return s;
  }
};

using Pair = std::tuple<std::string, std::string>;  // plant model, controller type

PlantPtr plant_of(const std::string& model) {
  if (model == "gantry") return std::make_shared<const GantryPlant>(GantryParameters{});
  return std::make_shared<const FeedDrivePlant>(paper000_feed_drive());
}

class ControllerContract : public ::testing::TestWithParam<Pair> {
 protected:
  const std::string& model() const { return std::get<0>(GetParam()); }
  const std::string& type() const { return std::get<1>(GetParam()); }
  PlantPtr plant() const { return plant_of(model()); }
  ControllerPtr make() const { return testing::controller(type(), plant()->channel_models(), kTs); }
};

TEST_P(ControllerContract, StateDimensionsMatchNames) {
  const auto c = make();
  const int channels = plant()->channels();
  const ControllerState s = c->make_state();
  EXPECT_EQ(s.axes, channels);
  EXPECT_EQ(s.states.size(), static_cast<std::size_t>(channels) * c->state_names().size());
  EXPECT_EQ(s.signals.size(), static_cast<std::size_t>(channels) * c->signal_names().size());
  EXPECT_EQ(c->type(), type());
  EXPECT_EQ(c->sample_time(), kTs);
}

TEST_P(ControllerContract, RestStaysAtRest) {
  // Zero disturbance, zero friction at zero speed, reference fixed: exactly zero force.
  const auto c = make();
  SimulationOptions o;
  o.sample_time_s = kTs;
  o.substeps = 2;
  const SimulationSummary s = simulate(*plant(), DisturbanceSet{}, StationaryPoint{}, *c, o);
  ASSERT_EQ(s.status, RunStatus::kCompleted);
  for (const AxisMetrics& a : s.metrics.axes) {
    EXPECT_EQ(a.tracking.max_abs, 0.0) << a.channel;
    EXPECT_EQ(a.peak_force_n, 0.0) << a.channel;
  }
}

TEST_P(ControllerContract, RerunWithFreshStateIsIdentical) {
  const auto c = make();
  DisturbanceSet d;
  d.add(std::make_shared<SinusoidalDisturbance>(2.0, 3.0, 0.1), {});
  SimulationOptions o;
  o.sample_time_s = kTs;
  o.substeps = 2;
  o.duration_s = 0.5;
  o.log_every = 1;
  o.abort.max_tracking_error_m = 1.0;  // the contract is determinism, not tracking quality
  const SimulationSummary a = simulate(*plant(), d, *testing::butterfly(), *c, o);
  const SimulationSummary b = simulate(*plant(), d, *testing::butterfly(), *c, o);
  EXPECT_FALSE(a.log.values.empty());
  EXPECT_TRUE(a.log.values == b.log.values);
}

TEST_P(ControllerContract, FollowsAReferenceItIsGiven) {
  // Every controller closes the loop on every plant: after a 0.5 mm step of the reference
  // at rest, the mean error over 0.5 s is well below the step. Paper 001's controllers form
  // s in millimetres here (length_unit 1e3): with metres and the paper's gains their command
  // stays below the carriages' Coulomb friction for a 0.5 mm error.
  class Step final : public Trajectory {
   public:
    std::string_view name() const override { return "step"; }
    double duration() const override { return 0.5; }
    PathSample evaluate(double) const override {
      PathSample s;
      s.position = Eigen::Vector2d(0.0105, -0.0195);
      return s;
    }
  };
  const bool paper001 = type() == "gismc" || type() == "modified_adaptive_smc" || type() == "smc_learning";
  std::map<std::string, double> gains;
  if (paper001) gains["length_unit"] = 1e3;
  // Gamma_bar is per unit of s: the paper's 1000 V per metre is 1 V per millimetre.
  if (paper001 && type() != "smc_learning") gains["gamma_bar"] = 1.0;
  const auto c = testing::controller(type(), plant()->channel_models(), kTs, gains);
  SimulationOptions o;
  o.sample_time_s = kTs;
  o.substeps = 2;
  o.initial_offset_m.assign(static_cast<std::size_t>(plant()->channels()), -0.5e-3);
  const SimulationSummary s = simulate(*plant(), DisturbanceSet{}, Step{}, *c, o);
  ASSERT_EQ(s.status, RunStatus::kCompleted) << s.reason;
  for (const AxisMetrics& a : s.metrics.axes) EXPECT_LT(a.tracking.mean_abs, 0.5 * 0.5e-3) << a.channel;
}

nlohmann::json scenario_with_gains(const std::string& model, const std::string& type,
                                   const nlohmann::json& gains) {
  nlohmann::json s = {{"sample_time_s", kTs},
                      {"substeps", 2},
                      {"trajectory", {{"kind", "circle"}, {"duration_s", 0.1}}},
                      {"controllers", {{{"type", type}, {"gains", gains}}}}};
  if (model == "gantry") s["plant"] = {{"model", "gantry"}};
  return s;
}

TEST_P(ControllerContract, GainsRoundTripThroughJson) {
  GainVector g(controller_gain_specs(type()));
  for (int i = 0; i < g.size(); ++i) g.set_normalized(i, 0.37 + 0.05 * i / g.size());
  nlohmann::json gains = nlohmann::json::object();
  for (int i = 0; i < g.size(); ++i) gains[g.specs()[static_cast<std::size_t>(i)].name] = g.value(i);
  const Scenario s = parse_scenario(
      nlohmann::json::parse(scenario_with_gains(model(), type(), gains).dump()), "roundtrip.json", ".");
  EXPECT_EQ(s.truth->model(), model());
  const GainVector& back = s.controllers.front().controller->gains();
  ASSERT_EQ(back.size(), g.size());
  for (int i = 0; i < g.size(); ++i) EXPECT_EQ(back.value(i), g.value(i)) << g.specs()[static_cast<std::size_t>(i)].name;
}

TEST_P(ControllerContract, OutOfBoundsGainsAreRejectedByName) {
  GainVector g(controller_gain_specs(type()));
  for (const GainSpec& spec : g.specs()) {
    for (const double bad : {spec.upper * 2.0 + 1.0, spec.lower - 1.0}) {
      const nlohmann::json doc = scenario_with_gains(model(), type(), {{spec.name, bad}});
      try {
        parse_scenario(doc, "bounds.json", ".");
        ADD_FAILURE() << spec.name << " = " << bad << " accepted";
      } catch (const InputError& e) {
        EXPECT_EQ(e.field(), "/controllers/0/gains/" + spec.name);
        EXPECT_NE(std::string(e.what()).find("must lie in"), std::string::npos) << e.what();
      }
    }
  }
  const nlohmann::json unknown = scenario_with_gains(model(), type(), {{"no_such_gain", 1.0}});
  EXPECT_THROW(parse_scenario(unknown, "bounds.json", "."), InputError);
}

INSTANTIATE_TEST_SUITE_P(EveryPlantAndController, ControllerContract,
                         ::testing::Combine(::testing::Values("feed_drive", "gantry"),
                                            ::testing::ValuesIn(controller_types())),
                         [](const auto& param_info) {
                           return std::get<0>(param_info.param) + "_" + std::get<1>(param_info.param);
                         });

TEST(FeedDrivePlant, AutodiffJacobianMatchesFiniteDifferences) {
  // d q'' / d(m, c, L, q', tau) through ceres::Jet against central differences.
  using Jet = ceres::Jet<double, 5>;
  const FrictionModel friction;  // smooth, v_s = 1e-5 m/s
  const double m = 88.08, c = 467.2, L = 45.5, v = 3e-6, tau = 120.0;
  AxisParametersT<Jet> p{Jet(m, 0), Jet(c, 1), Jet(L, 2)};
  const AxisDisturbanceT<Jet> d{Jet(300.0), Jet(100.0), Jet(50.0), Jet(10.0)};
  const Jet acc = axis_acceleration(p, friction, d, Jet(0.01), Jet(v, 3), Jet(tau, 4));
  const auto f = [&](double mm, double cc, double ll, double vv, double tt) {
    return axis_acceleration(AxisParameters{mm, cc, ll}, friction, AxisDisturbance{300.0, 100.0, 50.0, 10.0},
                             0.01, vv, tt);
  };
  const double x[5] = {m, c, L, v, tau};
  // Steps relative to each variable; the velocity step is small against v_s = 1e-5 m/s.
  const double h[5] = {1e-4, 1e-4, 1e-5, 1e-9, 1e-4};
  for (int i = 0; i < 5; ++i) {
    double plus[5], minus[5];
    for (int j = 0; j < 5; ++j) plus[j] = minus[j] = x[j];
    plus[i] += h[i];
    minus[i] -= h[i];
    const double fd = (f(plus[0], plus[1], plus[2], plus[3], plus[4]) -
                       f(minus[0], minus[1], minus[2], minus[3], minus[4])) / (2 * h[i]);
    EXPECT_NEAR(acc.v[i], fd, 1e-6 * std::max(1.0, std::abs(fd))) << "variable " << i;
  }
  EXPECT_DOUBLE_EQ(acc.a, f(m, c, L, v, tau));
}

}  // namespace
}  // namespace feedtune
