// The gantry's analytic loop (analysis/frequency_response.h): its linearisation against finite
// differences of the nonlinear dynamics, the measured response of the simulated loop against
// the analytic one on every carriage, the MIMO state map's poles against 1 + L of each
// loop-at-a-time, stability ending where each carriage's gain margin says, and what consumes
// the model (the sensitivity peak in the run's records, the tuner's metric availability).

#include "analysis/frequency_response.h"
#include "batch/metric_availability.h"
#include "cli_support.h"
#include "frequency_test_support.h"
#include "io/scenario_json.h"
#include "plant/gantry_plant.h"
#include "sim/learning.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <numbers>

namespace feedtune {
namespace {

constexpr double kPi = std::numbers::pi;
using Vec3 = Eigen::Vector3d;

// [q''] of the nonlinear gantry at (q, q') under F, no disturbance.
Vec3 acceleration(const GantryParameters& p, const Vec3& q, const Vec3& qd, const Vec3& f) {
  return gantry_acceleration<double>(p, q, qd, f, Vec3::Zero());
}

// The continuous model's A and B, and the outputs' rows, against central differences of the
// nonlinear dynamics at operating points that exercise every term: a yawed cross-arm (so the
// net carriage forces w0 and d(J^T w0)/dq are not zero), X of both signs (J_e's |X|), carriage
// velocities past and inside the tanh friction's knee (its slope L / v_s), Y away from zero
// (the Coriolis Jacobian's m_e Y q' terms).
TEST(GantryLinearisation, MatchesFiniteDifferencesOfTheNonlinearDynamics) {
  const GantryParameters p;
  struct Point {
    Vec3 q, qd;
  };
  for (const Point& o : {Point{Vec3(0.05, 0.003, 0.1), Vec3(0.02, 0.0, 0.03)},
                         Point{Vec3(-0.02, -0.001, -0.15), Vec3(-0.01, 0.0, 0.05)},
                         Point{Vec3(0.03, 0.002, 0.2), Vec3(4e-6, 0.0, -6e-6)}}) {
    const GantryLinearisation lin = linearise_gantry(p, o.q, o.qd);
    // F0 holds the motion: q'' = 0 there, so A needs no dM/dq q'' term.
    const Vec3 a0 = acceleration(p, o.q, o.qd, lin.force);
    EXPECT_LT(a0.norm(), 1e-9) << a0.transpose();
    Eigen::Matrix<double, 6, 6> a_fd;
    Eigen::Matrix<double, 6, 3> b_fd;
    Eigen::Matrix<double, 3, 6> position_fd, velocity_fd;
    // Steps: 1e-7 in q (m, rad) and in F (N); in q' 1e-9 m/s, far inside the 1e-5 m/s knee.
    for (int k = 0; k < 6; ++k) {
      const double h = k < 3 ? 1e-7 : 1e-9;
      Vec3 dq = Vec3::Zero(), dqd = Vec3::Zero();
      (k < 3 ? dq : dqd)[k % 3] = h;
      const Vec3 up = acceleration(p, o.q + dq, o.qd + dqd, lin.force),
                 down = acceleration(p, o.q - dq, o.qd - dqd, lin.force);
      // The upper rows are q' itself: d q' / d[q, q'] = [0, I].
      a_fd.col(k) << (k < 3 ? Vec3::Zero() : Vec3(Vec3::Unit(k - 3))), (up - down) / (2.0 * h);
      position_fd.col(k) =
          (gantry_carriages<double>(p, o.q + dq) - gantry_carriages<double>(p, o.q - dq)) /
          (2.0 * h);
      velocity_fd.col(k) = (gantry_jacobian<double>(p, o.q + dq) * (o.qd + dqd) -
                            gantry_jacobian<double>(p, o.q - dq) * (o.qd - dqd)) /
                           (2.0 * h);
    }
    for (int k = 0; k < 3; ++k) {
      const Vec3 df = 1e-7 * Vec3::Unit(k);
      b_fd.col(k) << Vec3::Zero(), (acceleration(p, o.q, o.qd, lin.force + df) -
                                    acceleration(p, o.q, o.qd, lin.force - df)) /
                                       2e-7;
    }
    // Each row against its own scale: A's rows mix the flexure's 3e4 N m/rad with 1e-2
    // Coriolis terms. Central differences at these steps are good to about 1e-8 of a row's
    // scale; the smallest term the model keeps (the Coriolis Jacobian here) is 1e-4 of it.
    constexpr double kRelative = 1e-6;
    const auto expect_rows = [&](const auto& fd, const auto& model, const char* what) {
      for (int r = 0; r < model.rows(); ++r) {
        const double scale = std::max(model.row(r).cwiseAbs().maxCoeff(), 1e-12);
        EXPECT_LT((fd.row(r) - model.row(r)).cwiseAbs().maxCoeff(), kRelative * scale)
            << what << " row " << r << " at q " << o.q.transpose() << " q' " << o.qd.transpose()
            << "\nfd    " << fd.row(r) << "\nmodel " << model.row(r);
      }
    };
    expect_rows(a_fd, lin.a, "A");
    expect_rows(b_fd, lin.b, "B");
    expect_rows(position_fd, lin.position, "position");
    expect_rows(velocity_fd, lin.velocity, "velocity");
  }
}

TEST(GantryLinearisation, RefusesAYawingOperatingPoint) {
  EXPECT_THROW(linearise_gantry(GantryParameters{}, Vec3::Zero(), Vec3(0.0, 0.01, 0.0)),
               std::invalid_argument);
}

// A PD or PID loop on the gantry (the gains of the gantry's own tests: about 50 Hz on a
// carriage's 8.5 kg), `sensor` a sensor block.
Scenario gantry_scenario(const std::string& type, const nlohmann::json& sensor, bool delay,
                         double kp = 8e5, double kd = 4e3) {
  nlohmann::json gains = {{"kp", kp}, {"kd", kd}};
  if (type == "pid") gains["ki"] = kp * 2.0 * kPi * 5.0;
  const nlohmann::json doc = {
      {"name", "gantry_loop"},
      {"plant", {{"model", "gantry"}, {"force_constant_n_per_v", 30.0}}},
      {"trajectory", {{"kind", "circle"}, {"radius_m", 0.02}, {"duration_s", 1.0}}},
      {"sample_time_s", 5e-5},
      {"substeps", 2},
      {"sensor", sensor},
      {"actuator", {{"force_limit_n", 300.0}, {"computation_delay", delay}}},
      {"controllers", {{{"name", type}, {"type", type}, {"gains", gains}}}}};
  return parse_scenario(doc, "gantry_loop.json", ".");
}

const nlohmann::json kIdeal = {{"kind", "ideal"}};
const nlohmann::json kEncoder = {{"kind", "realistic"}, {"encoder_resolution_m", 1e-9}};
const nlohmann::json kObserver = {
    {"kind", "observer"}, {"encoder_resolution_m", 1e-9}, {"observer_bandwidth_hz", 300.0}};

// The excitation of the agreement tests: 2 N RMS at 0.05 m/s. The default 20 N at 0.01 m/s
// reverses the 3 kg y carriage (its velocity swings by more than 0.01 m/s below 10 Hz), where
// Coulomb friction's step makes the response nonlinear.
ExcitationOptions gantry_excitation() {
  ExcitationOptions o;
  o.amplitude_n = 2.0;
  o.velocity_m_s = 0.05;
  o.period_samples = 1 << 14;
  return o;
}

// Measured against analytic, every carriage, line by line up to `up_to_hz`.
void expect_gantry_agreement(const Scenario& scenario, double up_to_hz, double gain_db,
                             double phase_deg) {
  const ExcitationOptions options = gantry_excitation();
  const double position = operating_position_m(options, scenario.options.sample_time_s);
  for (int channel = 0; channel < 3; ++channel) {
    const MeasuredResponse measured =
        measure_response(scenario, scenario.controllers.front(), channel, options);
    ASSERT_EQ(measured.status, RunStatus::kCompleted) << measured.reason;
    EXPECT_FALSE(measured.reversed) << "channel " << channel << ": " << measured.reason;
    EXPECT_FALSE(measured.saturated);
    const AnalyticResponse analytic =
        analytic_response(scenario, *scenario.controllers.front().controller, channel,
                          options.velocity_m_s, measured.response.frequency_hz, position);
    ASSERT_TRUE(analytic.available) << analytic.reason;
    EXPECT_TRUE(analytic.closed_loop_stable);
    const feedtune::testing::LoopAgreement agreement =
        feedtune::testing::expect_loop_responses_agree(measured.response, analytic.response,
                                                       up_to_hz, gain_db, phase_deg,
                                                       "channel " + std::to_string(channel));
    EXPECT_GE(agreement.compared, 25);
    std::printf("channel %d: worst %.3g dB, %.3g deg up to %g Hz\n", channel, agreement.worst_db,
                agreement.worst_deg, up_to_hz);
  }
}

// Ideal sensor: the loop is linear at constant velocity (the carriages never reverse), so the
// two agree to the integrator's accuracy and the linearisation's drift over the analysed
// periods (X and Y move 0.1 m, M(q) with them) over the whole band.
TEST(GantryLoop, MeasuredEqualsAnalyticForPdWithAnIdealSensor) {
  expect_gantry_agreement(gantry_scenario("pd", kIdeal, false), 8000.0, 0.1, 1.0);
}

// The encoder's filter and a sample of delay, and the observer: the 0.5 dB and 5
// degrees, up to 4 kHz (the nanometre counts stay far below the response to each line).
TEST(GantryLoop, MeasuredEqualsAnalyticForPdWithDelayAndAnEncoder) {
  expect_gantry_agreement(gantry_scenario("pd", kEncoder, true), 4000.0, 0.5, 5.0);
}

TEST(GantryLoop, MeasuredEqualsAnalyticForPidWithDelayAndTheObserver) {
  expect_gantry_agreement(gantry_scenario("pid", kObserver, true), 4000.0, 0.5, 5.0);
}

// The MIMO state map's eigenvalues are the closed loop's poles: the return difference
// det(I + L(z)), L the loop transfer matrix broken at all three commands, vanishes at each
// (det(I + L) is the ratio of the closed and the open loop's characteristic polynomials).
// 1 + L_i of one carriage at a time is no fair test here: the other carriages' poles that
// couple weakly into carriage i sit beside poles of L_i and cancel nearly.
TEST(GantryLoop, TheClosedLoopPolesAreTheZerosOfTheReturnDifference) {
  for (const auto& [type, sensor, delay] :
       {std::tuple{"pd", kIdeal, false}, std::tuple{"pd", kEncoder, true},
        std::tuple{"pid", kObserver, true}}) {
    const Scenario scenario = gantry_scenario(type, sensor, delay);
    const Controller& controller = *scenario.controllers.front().controller;
    const std::vector<Complex> poles = analytic_closed_loop_poles(scenario, controller, 0, 0.05);
    // Every carriage's map is the one loop's: the same poles.
    for (int channel = 1; channel < 3; ++channel)
      EXPECT_EQ(analytic_closed_loop_poles(scenario, controller, channel, 0.05).size(),
                poles.size());
    const auto g = [&](Complex z) {
      return analytic_return_difference_at(scenario, controller, 0.05, z);
    };
    int checked = 0;
    for (const Complex p : poles) {
      if (std::abs(p) < 1e-6) continue;  // delay states: the open loop has its poles there too
      const Complex gp = g(p);
      if (!std::isfinite(std::abs(gp))) continue;
      // One Newton step from p to the zero of det(I + L) (the slope by central differences):
      // within 1e-6 of the eigenvalue, as on the feed drive; a wrong loop (a delay, a
      // coupling or a filter state too many) moves the poles by 1e-3 or more.
      constexpr double kH = 1e-7;
      const Complex slope = (g(p + kH) - g(p - kH)) / (2.0 * kH);
      EXPECT_LT(std::abs(gp / slope), 1e-6) << type << " pole " << p;
      ++checked;
    }
    // The mechanics' six, the flexure's pair among them, and the laws' and sensors' states.
    EXPECT_GE(checked, 6) << type;
  }
}

// Each carriage's loop-at-a-time gain margin is where the MIMO loop loses stability when that
// carriage's gains alone are scaled: 0.97 x stable, 1.03 x unstable.
TEST(GantryLoop, StabilityEndsWhereEachCarriagesGainMarginSays) {
  const Scenario scenario = gantry_scenario("pd", kEncoder, true);
  const Controller& controller = *scenario.controllers.front().controller;
  std::vector<double> f;
  for (int i = 0; i <= 20000; ++i) f.push_back(1e-1 * std::pow(1e5, i / 20000.0));  // to 10 kHz
  for (int channel = 0; channel < 3; ++channel) {
    const AnalyticResponse r = analytic_response(scenario, controller, channel, 0.05, f);
    ASSERT_TRUE(r.closed_loop_stable);
    const LoopMargins m = loop_margins(r.response);
    ASSERT_TRUE(std::isfinite(m.gain_margin_db)) << channel;
    const double edge = std::pow(10.0, m.gain_margin_db / 20.0);
    for (const double factor : {0.97, 1.03}) {
      double radius = 0.0;
      for (const Complex p :
           analytic_closed_loop_poles(scenario, controller, channel, 0.05, 0.0, edge * factor))
        radius = std::max(radius, std::abs(p));
      EXPECT_EQ(radius < 1.0, factor < 1.0) << "channel " << channel << " at " << factor
                                            << " x its gain margin: largest pole " << radius;
    }
  }
}

// What consumes the model: the run's records carry each carriage's sensitivity peak, and a
// tuning job may bound it on the gantry (the refusal is the model's own, for the SMCs).
TEST(GantryLoop, RunsCarryTheSensitivityPeakAndTheTunerMayBoundIt) {
  const Scenario scenario = gantry_scenario("pd", kEncoder, true);
  EXPECT_EQ(metric_unavailable_reason(Metric::kSensitivityPeakDb, scenario), "");
  ScenarioRun run = run_controller(scenario, scenario.controllers.front());
  add_loop_figures(scenario, scenario.controllers.front(), run);  // as batch and simulate do
  ASSERT_EQ(run.summary.metrics.axes.size(), 3u);
  const ExcitationOptions defaults;
  for (int c = 0; c < 3; ++c) {
    const AxisMetrics& axis = run.summary.metrics.axes[static_cast<std::size_t>(c)];
    EXPECT_TRUE(axis.has_loop) << c;
    EXPECT_TRUE(axis.closed_loop_stable) << c;
    const SensitivityPeak peak = sensitivity_peak(
        scenario, *scenario.controllers.front().controller, c, defaults.velocity_m_s,
        operating_position_m(defaults, scenario.options.sample_time_s));
    EXPECT_DOUBLE_EQ(axis.sensitivity_peak_db, peak.peak_db) << c;
    EXPECT_GT(axis.sensitivity_peak_db, 0.0);
  }
  const Scenario smc =
      parse_scenario(nlohmann::json{{"name", "smc"},
                                    {"plant", {{"model", "gantry"}}},
                                    {"trajectory", {{"kind", "circle"}, {"duration_s", 0.1}}},
                                    {"sample_time_s", 5e-5},
                                    {"substeps", 2},
                                    {"controllers", {{{"name", "C1"}, {"type", "gismc"}}}}},
                     "smc.json", ".");
  EXPECT_NE(metric_unavailable_reason(Metric::kSensitivityPeakDb, smc).find("gismc"),
            std::string::npos);
}

// Every carriage's error line of trial `trial` at `frequency_hz`, by a DFT over 0.5 s to 1.5 s
// (whole periods of the tested frequency, away from the start transient and the ends).
Eigen::Vector3cd trial_lines(const Scenario& scenario, int trial, double frequency_hz) {
  const TimeSeries log = feedtune::testing::logged_trial(scenario, trial);
  const auto column = [&](const std::string& name) {
    return feedtune::testing::column_index(log, name);
  };
  const double ts = scenario.options.sample_time_s;
  const std::size_t width = log.columns.size();
  Eigen::Vector3cd lines = Eigen::Vector3cd::Zero();
  int c = 0;
  for (const char* name : {"x1", "x2", "y"}) {
    const std::size_t ref = column(std::string("ref_") + name),
                      pos = column(std::string("pos_") + name);
    for (std::size_t k = 10000; k < 30000; ++k) {
      const double e = log.values[k * width + ref] - log.values[k * width + pos];
      lines[c] += e * std::polar(1.0, -2.0 * kPi * frequency_hz * static_cast<double>(k) * ts);
    }
    ++c;
  }
  return lines;
}

// The learning law on the gantry's coupled loop: every carriage learns at once, so trial 2's
// error lines are ((1 - Q) I + Q (I - gamma z^lead G)) times trial 1's, G the 3 x 3 positions
// per offsets. A sinusoidal force on every carriage puts a line into trial 1's errors; the
// machine is linear there (no Coulomb friction, a 1 mm circle: M(q) hardly changes).
TEST(GantryLoop, TheMeasuredTrialToTrialMapIsTheAnalyticCoupledOne) {
  for (const double f : {12.0, 30.0}) {
    const nlohmann::json doc = {
        {"name", "gantry_learning"},
        {"plant",
         {{"model", "gantry"},
          {"gantry", {{"coulomb1_n", 0.0}, {"coulomb2_n", 0.0}, {"coulomb_y_n", 0.0}}}}},
        {"trajectory", {{"kind", "circle"}, {"radius_m", 1e-3}, {"duration_s", 2.0}}},
        {"sample_time_s", 5e-5},
        {"substeps", 2},
        {"disturbances", {{{"kind", "sinusoid"}, {"amplitude_n", 20.0}, {"frequency_hz", f}}}},
        {"sensor", {{"kind", "ideal"}}},
        {"trials", 2},
        {"learning", {{"gain", 0.8}, {"lead_samples", 5}, {"q_cutoff_hz", 80.0}}},
        {"controllers", {{{"name", "pd"}, {"type", "pd"}, {"gains", {{"kp", 8e5}, {"kd", 4e3}}}}}}};
    const Scenario scenario = parse_scenario(doc, "gantry_learning.json", ".");
    const LearningResponse analytic =
        learning_response(scenario, scenario.controllers.front(), 0, 0.01, {f});
    ASSERT_TRUE(analytic.available) << analytic.reason;
    const Eigen::Matrix3cd step =
        analytic.residual[0] * Eigen::Matrix3cd::Identity() + analytic.map[0];
    const Eigen::Vector3cd e1 = trial_lines(scenario, 1, f), e2 = trial_lines(scenario, 2, f);
    const Eigen::Vector3cd predicted = step * e1;
    // The diagonal alone (each carriage learning as if alone) is off by the coupling.
    const Eigen::Vector3cd decoupled = step.diagonal().cwiseProduct(e1);
    std::printf("%g Hz: |e2 - predicted| / |e1| = %.3g, the coupling's share %.3g\n", f,
                (e2 - predicted).norm() / e1.norm(), (predicted - decoupled).norm() / e1.norm());
    EXPECT_LT((e2 - predicted).norm(), 1e-3 * e1.norm()) << f << " Hz";
    EXPECT_GT((predicted - decoupled).norm(), 1e-2 * e1.norm()) << "the coupling matters";
  }
}

// Through the binary on the shipped gantry scenario: every controller and carriage has its
// analytic loop beside the measured one, and they agree where the 0.5 um encoder lets the
// measurement resolve the loop (the phase margin, the modulus margin, the bandwidth; the
// gain margin's crossover near 2 kHz is below a count at the default 20 N).
class GantryFrequencyCli : public testing::ScratchDirTest {
 protected:
  GantryFrequencyCli() : ScratchDirTest("feedtune_gantry_frequency_") {}
};

TEST_F(GantryFrequencyCli, WritesTheAnalyticLoopOfEveryCarriage) {
  const std::string scenario = std::string(FEEDTUNE_SOURCE_DIR) + "/scenarios/gantry/pd.json";
  const auto r = testing::run_feedtune("frequency " + scenario + " -o " + path("f.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output.find("analytic: the analytic response is"), std::string::npos) << r.output;
  const nlohmann::json doc = testing::read_json(path("f.json"));
  EXPECT_GT(doc["excitation"]["operating_position_m"].get<double>(), 0.0);
  ASSERT_EQ(doc["loops"].size(), 6u);  // pd and pid on x1, x2 and y
  for (const auto& loop : doc["loops"]) {
    EXPECT_EQ(loop["measured"]["status"], "completed");
    EXPECT_FALSE(loop["measured"]["reversed"].get<bool>()) << loop["channel"];
    ASSERT_TRUE(loop["analytic"]["available"].get<bool>()) << loop["analytic"]["reason"];
    EXPECT_TRUE(loop["analytic"]["closed_loop_stable"].get<bool>());
    const auto& m = loop["measured"]["margins"];
    const auto& a = loop["analytic"]["margins"];
    EXPECT_NEAR(m["phase_margin_deg"].get<double>(), a["phase_margin_deg"].get<double>(), 0.5)
        << loop["controller"] << " " << loop["channel"];
    EXPECT_NEAR(m["bandwidth_hz"].get<double>() / a["bandwidth_hz"].get<double>(), 1.0, 0.02);
    EXPECT_NEAR(m["modulus_margin"].get<double>(), a["modulus_margin"].get<double>(), 0.02);
  }
  // `simulate` records carry each carriage's sensitivity peak.
  const auto s = testing::run_feedtune("simulate " + scenario + " -q -o " + path("s.json"));
  ASSERT_EQ(s.exit_code, 0) << s.output;
  const nlohmann::json runs = testing::read_json(path("s.json"));
  for (const auto& run : runs["runs"]) {
    ASSERT_EQ(run["metrics"]["axes"].size(), 3u);
    for (const auto& axis : run["metrics"]["axes"]) {
      EXPECT_TRUE(axis["closed_loop_stable"].get<bool>()) << run["controller"];
      EXPECT_GT(axis["sensitivity_peak_db"].get<double>(), 0.0) << run["controller"];
    }
  }
}

}  // namespace
}  // namespace feedtune
