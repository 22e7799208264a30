#include "io/scenario_json.h"

#include "controller/registry.h"
#include "io/gantry_json.h"
#include "io/json_reader.h"
#include "io/text_file.h"
#include "io/user_path_csv.h"
#include "plant/feed_drive_plant.h"
#include "plant/gantry_plant.h"
#include "trajectory/builtin.h"

#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

namespace feedtune {

namespace {

PlantPtr read_gantry_plant(JsonReader& r) {
  GantryParameters p;
  if (r.has("gantry")) {
    JsonReader g = r.object("gantry");
    p = read_gantry_parameters(g);
  }
  GantryMotor motor;
  motor.force_constant =
      r.number("force_constant_n_per_v", motor.force_constant, NumberRule::kPositive);
  motor.resistance = r.number("resistance_ohm", motor.resistance, NumberRule::kNonNegative);
  r.finish();
  try {
    return std::make_shared<const GantryPlant>(p, motor);
  } catch (const std::invalid_argument& e) {
    throw InputError(r.file(), r.pointer("gantry"), "", e.what());
  }
}

PlantPtr read_plant(JsonReader r) {
  const std::string model = r.string("model", "feed_drive", {"feed_drive", "gantry"});
  if (model == "gantry") return read_gantry_plant(r);
  const std::string preset = r.string("preset", "paper000", {"paper000"});
  FeedDrive drive = paper000_feed_drive();
  (void)preset;
  if (r.has("axes")) {
    const nlohmann::json& axes = r.array("axes");
    if (axes.empty() || axes.size() > 2) r.fail("axes", "expected 1 or 2 axes");
    FeedDrive custom;
    for (std::size_t i = 0; i < axes.size(); ++i) {
      const std::size_t base = std::min<std::size_t>(i, drive.axes.size() - 1);
      JsonReader a(axes[i], fmt::format("{}/{}", r.pointer("axes"), i), r.file());
      AxisParameters p = drive.axes[base];
      MotorConstants m = drive.motors[base];
      p.mass = a.number("mass_kg", p.mass, NumberRule::kPositive);
      p.viscous = a.number("viscous_n_s_per_m", p.viscous, NumberRule::kNonNegative);
      p.coulomb = a.number("coulomb_n", p.coulomb, NumberRule::kNonNegative);
      m.force_constant =
          a.number("force_constant_n_per_a", m.force_constant, NumberRule::kPositive);
      m.resistance = a.number("resistance_ohm", m.resistance, NumberRule::kNonNegative);
      a.finish();
      custom.axes.push_back(p);
      custom.motors.push_back(m);
    }
    drive.axes = custom.axes;
    drive.motors = custom.motors;
  }
  if (r.has("friction")) {
    JsonReader f = r.object("friction");
    const std::string shape = f.string("shape", "smooth", {"smooth", "sign"});
    drive.friction.shape = shape == "sign" ? FrictionShape::kSign : FrictionShape::kSmooth;
    drive.friction.velocity_scale =
        f.number("velocity_scale_m_per_s", drive.friction.velocity_scale, NumberRule::kPositive);
    f.finish();
  }
  r.finish();
  return std::make_shared<const FeedDrivePlant>(drive);
}

}  // namespace

namespace {
TrajectoryPtr read_trajectory_unchecked(JsonReader& r, const std::string& base_dir);
}  // namespace

TrajectoryPtr read_trajectory(JsonReader r, const std::string& base_dir) {
  try {
    return read_trajectory_unchecked(r, base_dir);
  } catch (const std::invalid_argument& e) {
    // A trajectory's own consistency rules (a ramp longer than the run, ...) are input errors
    // of the file that sets them (found by the study fuzzer: no file was named).
    throw InputError(r.file(), r.pointer().empty() ? "/" : r.pointer(), "", e.what());
  }
}

namespace {
TrajectoryPtr read_trajectory_unchecked(JsonReader& r, const std::string& base_dir) {
  const std::string kind = r.required_string(
      "kind", {"butterfly", "circle", "heart", "cardioid", "step", "s_curve", "csv"});
  // A point [m] or a per-axis limit given as [x, y] (a one-axis machine reads x).
  const auto pair = [&r](const std::string& key, const Eigen::Vector2d& fallback, bool positive) {
    if (!r.has(key)) return fallback;
    const std::vector<double> v = r.numbers(key);
    if (v.size() != 2) r.fail(key, "expected two numbers, [x, y]");
    if (positive && !(v[0] > 0.0 && v[1] > 0.0)) r.fail(key, "expected numbers > 0");
    return Eigen::Vector2d(v[0], v[1]);
  };
  TrajectoryPtr t;
  if (kind == "butterfly") {
    ButterflyOptions o;
    o.period_s = r.number("period_s", o.period_s, NumberRule::kPositive);
    o.amplitude_m = r.number("amplitude_m", o.amplitude_m, NumberRule::kPositive);
    t = make_butterfly(o);
  } else if (kind == "circle") {
    CircleOptions o;
    o.radius_m = r.number("radius_m", o.radius_m, NumberRule::kPositive);
    o.frequency_hz = r.number("frequency_hz", o.frequency_hz, NumberRule::kPositive);
    o.duration_s = r.number("duration_s", o.duration_s, NumberRule::kPositive);
    o.ramp_in_s = r.number("ramp_in_s", o.ramp_in_s, NumberRule::kNonNegative);
    o.clockwise = r.string("direction", "cw", {"cw", "ccw"}) == "cw";
    t = make_circle(o);
  } else if (kind == "step") {
    StepOptions o;
    o.size_m = pair("size_m", o.size_m, false);
    o.time_s = r.number("time_s", o.time_s, NumberRule::kNonNegative);
    o.duration_s = r.number("duration_s", o.duration_s, NumberRule::kPositive);
    t = make_step(o);
  } else if (kind == "s_curve") {
    SCurveOptions o;
    o.from_m = pair("from_m", o.from_m, false);
    o.to_m = pair("to_m", o.to_m, false);
    o.max_velocity_m_per_s = pair("max_velocity_m_per_s", o.max_velocity_m_per_s, true);
    o.max_acceleration_m_per_s2 =
        pair("max_acceleration_m_per_s2", o.max_acceleration_m_per_s2, true);
    o.max_jerk_m_per_s3 = pair("max_jerk_m_per_s3", o.max_jerk_m_per_s3, true);
    o.start_time_s = r.number("start_time_s", o.start_time_s, NumberRule::kNonNegative);
    o.hold_s = r.number("hold_s", o.hold_s, NumberRule::kNonNegative);
    t = make_s_curve(o);
  } else if (kind == "heart") {
    HeartOptions o;
    o.period_s = r.number("period_s", o.period_s, NumberRule::kPositive);
    o.duration_s = r.number("duration_s", o.duration_s, NumberRule::kPositive);
    o.scale = r.number("scale", o.scale, NumberRule::kPositive);
    t = make_heart(o);
  } else if (kind == "cardioid") {
    CardioidOptions o;
    o.size_m = r.number("size_m", o.size_m, NumberRule::kPositive);
    o.period_s = r.number("period_s", o.period_s, NumberRule::kPositive);
    // One traversal unless the file asks for more (or less) time.
    o.duration_s = r.number("duration_s", o.period_s, NumberRule::kPositive);
    t = make_cardioid(o);
  } else {
    std::filesystem::path file = r.required_string("file");
    if (file.is_relative()) file = std::filesystem::path(base_dir) / file;
    const std::string delimiter = r.string("delimiter", "auto", {"auto", ",", ";", "tab"});
    t = load_user_path(file.string(), CsvDialect{*delimiter_from_name(delimiter),
                                                 "the trajectory's \"delimiter\" (" +
                                                     r.pointer("delimiter") + ")"});
  }
  r.finish();
  return t;
}
}  // namespace

namespace {

void read_disturbances(const nlohmann::json& list, const std::string& pointer,
                       const std::string& file, std::uint64_t seed, Scenario& s) {
  for (std::size_t i = 0; i < list.size(); ++i) {
    JsonReader r(list[i], fmt::format("{}/{}", pointer, i), file);
    const std::string kind = r.required_string("kind", {"none", "constant", "paper000", "sinusoid",
                                                        "step", "random", "parameter_mismatch"});
    const std::vector<int> axes = r.integers("axes", 0, s.nominal->channels() - 1);
    const bool gantry = s.nominal->model() == "gantry";
    std::shared_ptr<const DisturbanceComponent> c;
    if (kind == "constant") {
      c = std::make_shared<ConstantDisturbance>(r.required_number("force_n"));
    } else if (kind == "paper000") {
      const std::string form = r.string("form", "reference", {"reference", "state"});
      Paper000Disturbance::Coefficients k;
      k.constant_n = r.number("constant_n", k.constant_n);
      k.position_n_per_m = r.number("position_n_per_m", k.position_n_per_m);
      k.velocity_n_s_per_m = r.number("velocity_n_s_per_m", k.velocity_n_s_per_m);
      k.acceleration_kg = r.number("acceleration_kg", k.acceleration_kg);
      if (gantry && form == "state" && k.acceleration_kg != 0.0) {
        r.fail("form", "the state form's acceleration term adds mass to a carriage, which couples "
                       "the gantry's carriages: use form \"reference\" or acceleration_kg 0");
      }
      c = std::make_shared<Paper000Disturbance>(form == "state"
                                                    ? Paper000Disturbance::Form::kState
                                                    : Paper000Disturbance::Form::kReference,
                                                k);
    } else if (kind == "sinusoid") {
      c = std::make_shared<SinusoidalDisturbance>(
          r.required_number("amplitude_n"),
          r.required_number("frequency_hz", NumberRule::kPositive), r.number("phase_rad", 0.0));
    } else if (kind == "step") {
      c = std::make_shared<StepDisturbance>(r.required_number("force_n"),
                                            r.required_number("time_s", NumberRule::kNonNegative));
    } else if (kind == "random") {
      const double rms = r.required_number("rms_n", NumberRule::kNonNegative);
      const double f_min = r.number("f_min_hz", 1.0, NumberRule::kPositive);
      const double f_max = r.number("f_max_hz", 100.0, NumberRule::kPositive);
      if (f_max < f_min) r.fail("f_max_hz", "must be >= f_min_hz");
      const auto tones = static_cast<int>(r.integer("tones", 64, 1));
      const auto component_seed = static_cast<std::uint64_t>(
          r.integer("seed", static_cast<long long>(seed + 1000003ULL * (i + 1)), 0,
                    std::numeric_limits<long long>::max()));
      c = std::make_shared<RandomDisturbance>(rms, f_min, f_max, tones, component_seed);
    } else if (kind == "parameter_mismatch") {
      ParameterMismatch m;
      m.mass = r.number("mass", 0.0);
      m.viscous = r.number("viscous", 0.0);
      m.coulomb = r.number("coulomb", 0.0);
      for (const auto& [key, value] :
           {std::pair{"mass", m.mass}, {"viscous", m.viscous}, {"coulomb", m.coulomb}}) {
        if (!(value > -1.0))
          r.fail(key, "relative mismatch must be > -1 (the parameter stays positive)");
      }
      s.truth = s.truth->with_mismatch(m, axes);
    }
    r.finish();
    if (c) s.disturbances.add(c, axes);
  }
}

SensorModel read_sensor(JsonReader r) {
  SensorModel m;
  const std::string kind = r.string("kind", "ideal", {"ideal", "realistic", "observer"});
  m.kind = kind == "realistic" ? SensorKind::kRealistic
                               : (kind == "observer" ? SensorKind::kObserver : SensorKind::kIdeal);
  if (m.kind == SensorKind::kObserver) {
    m.observer_bandwidth_hz =
        r.number("observer_bandwidth_hz", m.observer_bandwidth_hz, NumberRule::kPositive);
  }
  if (m.kind != SensorKind::kIdeal) {
    m.encoder_resolution_m =
        r.number("encoder_resolution_m", m.encoder_resolution_m, NumberRule::kNonNegative);
    m.noise_std_m = r.number("noise_std_m", m.noise_std_m, NumberRule::kNonNegative);
    m.velocity_filter_hz =
        r.number("velocity_filter_hz", m.velocity_filter_hz, NumberRule::kPositive);
    m.acceleration_filter_hz =
        r.number("acceleration_filter_hz", m.acceleration_filter_hz, NumberRule::kPositive);
  }
  r.finish();
  return m;
}

}  // namespace

void apply_gains(GainVector& g, const nlohmann::json* gains, const std::string& pointer,
                 const std::string& file) {
  if (!gains) return;
  if (!gains->is_object())
    throw InputError(file, pointer, describe(*gains), "expected an object of gains");
  for (auto it = gains->begin(); it != gains->end(); ++it) {
    const std::string p = pointer + "/" + it.key();
    if (!it->is_number()) throw InputError(file, p, describe(*it), "expected a number");
    try {
      g.set(it.key(), it->get<double>());
    } catch (const std::invalid_argument& e) {
      throw InputError(file, p, describe(*it), e.what());
    }
  }
}

int read_count(JsonReader& r, const std::string& key, int fallback) {
  const long long value = r.integer(key, fallback, 1);
  if (value > std::numeric_limits<int>::max()) {
    r.fail(key, fmt::format("must be <= {} (a 32-bit count)", std::numeric_limits<int>::max()));
  }
  return static_cast<int>(value);
}

void throw_size_error(const SizeCheck& check, const nlohmann::json& document,
                      const std::string& file, int log_every) {
  if (check.rule == SizeRule::kMemory && check.log_is_the_cause) {
    throw InputError(file, "--log-every", std::to_string(log_every), check.message);
  }
  std::string pointer = "/sample_time_s";
  if (check.rule == SizeRule::kSteps &&
      (document.contains("substeps") || document.contains("trials"))) {
    pointer = document.contains("substeps") ? "/substeps" : "/trials";
  } else if (check.rule != SizeRule::kSampleTime) {
    const nlohmann::json* trajectory =
        document.contains("trajectory") && document["trajectory"].is_object()
            ? &document["trajectory"]
            : nullptr;
    if (document.contains("duration_s")) {
      pointer = "/duration_s";
    } else if (trajectory && trajectory->contains("duration_s")) {
      pointer = "/trajectory/duration_s";
    } else if (trajectory && trajectory->contains("period_s") &&
               trajectory->value("kind", "") == "butterfly") {
      pointer = "/trajectory/period_s";
    }
  }
  const nlohmann::json::json_pointer at(pointer);
  throw InputError(file, pointer, document.contains(at) ? describe(document[at]) : std::string(),
                   check.message);
}

namespace {

GainVector read_gains(const std::string& type, const nlohmann::json* gains,
                      const std::string& pointer, const std::string& file) {
  GainVector g(controller_gain_specs(type));
  apply_gains(g, gains, pointer, file);
  return g;
}

}  // namespace

Scenario parse_scenario(const nlohmann::json& document, const std::string& file,
                        const std::string& base_dir) {
  JsonReader r(document, "", file);
  Scenario s;
  s.source_file = file;
  s.name = r.file_name("name", std::filesystem::path(file).stem().string());
  s.description = r.string("description", "");
  SimulationOptions& o = s.options;
  o.seed =
      static_cast<std::uint64_t>(r.integer("seed", 1, 0, std::numeric_limits<long long>::max()));
  o.sample_time_s = r.number("sample_time_s", o.sample_time_s, NumberRule::kPositive);
  if (const SizeCheck c = check_sample_time(o.sample_time_s); !c.ok()) {
    r.fail("sample_time_s", c.message);
  }
  o.substeps = read_count(r, "substeps", o.substeps);
  o.duration_s = r.number("duration_s", 0.0, NumberRule::kPositive);
  o.memory_limit_bytes =
      r.number("memory_limit_gib", kDefaultMemoryLimitGib, NumberRule::kPositive) * kBytesPerGib;

  s.nominal = r.has("plant") ? read_plant(r.object("plant"))
                             : std::make_shared<const FeedDrivePlant>(paper000_feed_drive());
  s.truth = s.nominal;
  s.trajectory = read_trajectory(r.object("trajectory"), base_dir);
  if (o.duration_s > s.trajectory->duration() + 1e-12) {
    r.fail("duration_s",
           fmt::format("must not exceed the trajectory's duration {} s", s.trajectory->duration()));
  }
  if (r.has("disturbances")) {
    read_disturbances(r.array("disturbances"), r.pointer("disturbances"), file, o.seed, s);
  }
  if (r.has("sensor")) o.sensor = read_sensor(r.object("sensor"));
  if (r.has("actuator")) {
    JsonReader a = r.object("actuator");
    o.actuator.force_limit_n =
        a.number("force_limit_n", std::numeric_limits<double>::infinity(), NumberRule::kPositive);
    o.actuator.computation_delay = a.boolean("computation_delay", false);
    a.finish();
  }
  if (r.has("abort")) {
    JsonReader a = r.object("abort");
    o.abort.max_tracking_error_m =
        a.number("max_tracking_error_m", o.abort.max_tracking_error_m, NumberRule::kPositive);
    o.abort.max_contour_error_m =
        a.number("max_contour_error_m", o.abort.max_contour_error_m, NumberRule::kPositive);
    o.abort.max_saturation_time_s =
        a.number("max_saturation_time_s", o.abort.max_saturation_time_s, NumberRule::kPositive);
    a.finish();
  }
  if (r.has("metrics")) {
    JsonReader m = r.object("metrics");
    o.metrics.contour = m.boolean("contour", true);
    o.metrics.contour_search.window_s =
        m.number("contour_window_s", o.metrics.contour_search.window_s, NumberRule::kPositive);
    o.metrics.convergence_band_factor = m.number(
        "convergence_band_factor", o.metrics.convergence_band_factor, NumberRule::kPositive);
    o.metrics.steady_state_fraction =
        m.number("steady_state_fraction", o.metrics.steady_state_fraction, NumberRule::kPositive);
    if (o.metrics.steady_state_fraction > 1.0) m.fail("steady_state_fraction", "must be in (0, 1]");
    o.metrics.chatter_cutoff_hz =
        m.number("chatter_cutoff_hz", o.metrics.chatter_cutoff_hz, NumberRule::kPositive);
    if (m.has("settle_band_um"))
      o.metrics.settle_band_m = m.number("settle_band_um", 0.0, NumberRule::kPositive) * 1e-6;
    o.metrics.ballbar_window_deg =
        m.number("ballbar_window_deg", o.metrics.ballbar_window_deg, NumberRule::kPositive);
    if (o.metrics.ballbar_window_deg > 45.0)
      m.fail("ballbar_window_deg", "must be <= 45 (half the angle between quadrant crossings)");
    m.finish();
  }
  o.initial_offset_m = r.numbers("initial_offset_m");
  if (!o.initial_offset_m.empty() &&
      static_cast<int>(o.initial_offset_m.size()) != s.nominal->channels()) {
    r.fail("initial_offset_m", fmt::format("expected {} entries, one per channel",
                                           s.nominal->channels()));
  }
  s.trials.trials = read_count(r, "trials", 1);
  if (r.has("learning")) {
    JsonReader l = r.object("learning");
    LearningOptions& lo = s.trials.learning;
    const std::string law = l.string("law", "standard", {"standard", "as_published"});
    lo.law = law == "as_published" ? LearningOptions::Law::kAsPublished
                                   : LearningOptions::Law::kStandard;
    lo.gain = l.number("gain", lo.gain, NumberRule::kNonNegative);
    lo.lead_samples = static_cast<int>(l.integer("lead_samples", lo.lead_samples, 0, 1000000));
    lo.q_cutoff_hz = l.number("q_cutoff_hz", lo.q_cutoff_hz, NumberRule::kPositive);
    if (!(lo.q_cutoff_hz * o.sample_time_s < 0.5)) {
      l.fail("q_cutoff_hz", fmt::format("must be below the Nyquist frequency {:.6g} Hz",
                                        0.5 / o.sample_time_s));
    }
    l.finish();
  }

  const nlohmann::json& controllers = r.array("controllers");
  if (controllers.empty()) r.fail("controllers", "expected at least one controller");
  for (std::size_t i = 0; i < controllers.size(); ++i) {
    const std::string p = fmt::format("{}/{}", r.pointer("controllers"), i);
    JsonReader c(controllers[i], p, file);
    const std::string type = c.required_string("type", controller_types());
    const std::string name = c.file_name("name", type);
    for (const ScenarioController& other : s.controllers) {
      if (other.name == name) c.fail("name", "controller names must be unique in a scenario");
    }
    const nlohmann::json* gains = nullptr;
    if (c.has("gains")) {
      c.object("gains");  // marks the key used and checks it is an object
      gains = &c.value().at("gains");
    }
    GainVector g = read_gains(type, gains, c.pointer("gains"), file);
    const bool learns = c.boolean("learning", true);
    c.finish();
    try {
      s.controllers.push_back(ScenarioController{
          name, make_controller(type, g, s.nominal->channel_models(), o.sample_time_s), learns});
    } catch (const std::invalid_argument& e) {
      throw InputError(file, p, "", e.what());
    }
  }
  r.finish();

  // Before anything is allocated for the run (validate() repeats it for one controller, but
  // without the field to name).
  if (const SizeCheck size = check_scenario_size(s); !size.ok()) {
    throw_size_error(size, document, file, o.log_every);
  }
  if (const std::string err =
          validate(o, *s.truth, *s.controllers.front().controller, *s.trajectory);
      !err.empty()) {
    throw InputError(file, "", "", err);
  }
  return s;
}

Scenario load_scenario(const std::string& path) {
  return as_input_error(path, [&]() -> Scenario {
    const nlohmann::json document = read_json_file(path);
    const std::string base = std::filesystem::path(path).parent_path().string();
    return parse_scenario(document, path, base.empty() ? "." : base);
  });
}

}  // namespace feedtune
