// One contract every registered controller passes, and the plant's autodiff Jacobian.

#include "controller/registry.h"
#include "core/input_error.h"
#include "io/scenario_json.h"
#include "plant/feed_drive.h"
#include "sim/simulator.h"

#include "test_support.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>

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

class ControllerContract : public ::testing::TestWithParam<std::string> {};

TEST_P(ControllerContract, StateDimensionsMatchNames) {
  const FeedDrive drive = paper000_feed_drive();
  const auto c = testing::controller(GetParam(), drive, kTs);
  const ControllerState s = c->make_state();
  EXPECT_EQ(s.axes, 2);
  EXPECT_EQ(s.states.size(), 2 * c->state_names().size());
  EXPECT_EQ(s.signals.size(), 2 * c->signal_names().size());
  EXPECT_EQ(c->type(), GetParam());
  EXPECT_EQ(c->sample_time(), kTs);
}

TEST_P(ControllerContract, RestStaysAtRest) {
  // Zero disturbance, zero friction at zero speed, reference fixed: exactly zero force.
  const FeedDrive drive = paper000_feed_drive();
  const auto c = testing::controller(GetParam(), drive, kTs);
  SimulationOptions o;
  o.sample_time_s = kTs;
  o.substeps = 2;
  const SimulationSummary s = simulate(drive, DisturbanceSet{}, StationaryPoint{}, *c, o);
  ASSERT_EQ(s.status, RunStatus::kCompleted);
  for (const AxisMetrics& a : s.metrics.axes) {
    EXPECT_EQ(a.tracking.max_abs, 0.0);
    EXPECT_EQ(a.peak_force_n, 0.0);
  }
}

TEST_P(ControllerContract, RerunWithFreshStateIsIdentical) {
  const FeedDrive drive = paper000_feed_drive();
  const auto c = testing::controller(GetParam(), drive, kTs);
  DisturbanceSet d;
  d.add(std::make_shared<Paper000Disturbance>(Paper000Disturbance::Form::kReference,
                                              Paper000Disturbance::Coefficients{}), {});
  SimulationOptions o;
  o.sample_time_s = kTs;
  o.substeps = 2;
  o.duration_s = 0.5;
  o.log_every = 1;
  const SimulationSummary a = simulate(drive, d, *testing::butterfly(), *c, o);
  const SimulationSummary b = simulate(drive, d, *testing::butterfly(), *c, o);
  EXPECT_TRUE(a.log.values == b.log.values);
}

nlohmann::json scenario_with_gains(const std::string& type, const nlohmann::json& gains) {
  return {{"sample_time_s", kTs},
          {"substeps", 2},
          {"trajectory", {{"kind", "circle"}, {"duration_s", 0.1}}},
          {"controllers", {{{"type", type}, {"gains", gains}}}}};
}

TEST_P(ControllerContract, GainsRoundTripThroughJson) {
  GainVector g(controller_gain_specs(GetParam()));
  for (int i = 0; i < g.size(); ++i) g.set_normalized(i, 0.37 + 0.05 * i / g.size());
  nlohmann::json gains = nlohmann::json::object();
  for (int i = 0; i < g.size(); ++i) gains[g.specs()[static_cast<std::size_t>(i)].name] = g.value(i);
  const Scenario s = parse_scenario(nlohmann::json::parse(scenario_with_gains(GetParam(), gains).dump()),
                                    "roundtrip.json", ".");
  const GainVector& back = s.controllers.front().controller->gains();
  ASSERT_EQ(back.size(), g.size());
  for (int i = 0; i < g.size(); ++i) EXPECT_EQ(back.value(i), g.value(i)) << g.specs()[static_cast<std::size_t>(i)].name;
}

TEST_P(ControllerContract, OutOfBoundsGainsAreRejectedByName) {
  GainVector g(controller_gain_specs(GetParam()));
  for (const GainSpec& spec : g.specs()) {
    for (const double bad : {spec.upper * 2.0 + 1.0, spec.lower - 1.0}) {
      const nlohmann::json doc = scenario_with_gains(GetParam(), {{spec.name, bad}});
      try {
        parse_scenario(doc, "bounds.json", ".");
        ADD_FAILURE() << spec.name << " = " << bad << " accepted";
      } catch (const InputError& e) {
        EXPECT_EQ(e.field(), "/controllers/0/gains/" + spec.name);
        EXPECT_NE(std::string(e.what()).find("must lie in"), std::string::npos) << e.what();
      }
    }
  }
  const nlohmann::json unknown = scenario_with_gains(GetParam(), {{"no_such_gain", 1.0}});
  EXPECT_THROW(parse_scenario(unknown, "bounds.json", "."), InputError);
}

INSTANTIATE_TEST_SUITE_P(AllRegistered, ControllerContract, ::testing::ValuesIn(controller_types()),
                         [](const auto& param_info) { return param_info.param; });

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
