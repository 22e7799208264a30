#include "io/gantry_json.h"

#include "io/json_reader.h"
#include "io/results_json.h"
#include "io/scenario_json.h"

#include <fmt/format.h>

#include <omp.h>

#include <filesystem>
#include <limits>

namespace feedtune {

namespace {

constexpr double kUm = 1e6;

/// The keys of a `gantry` block and the parameters they set, in the order they are written.
std::vector<std::pair<const char*, double*>> gantry_fields(GantryParameters& p) {
  return {{"m1_kg", &p.m1},
          {"m2_kg", &p.m2},
          {"m_ca_kg", &p.m_ca},
          {"l_ca_m", &p.l_ca},
          {"w_ca_m", &p.w_ca},
          {"m_e_kg", &p.m_e},
          {"l_e_m", &p.l_e},
          {"k_tau1_n_m_per_rad", &p.k_tau1},
          {"k_tau2_n_m_per_rad", &p.k_tau2},
          {"mu_tau1_n_m_s_per_rad", &p.mu_tau1},
          {"mu_tau2_n_m_s_per_rad", &p.mu_tau2},
          {"mu_k1_n_s_per_m", &p.mu_k1},
          {"mu_k2_n_s_per_m", &p.mu_k2},
          {"mu_ky_n_s_per_m", &p.mu_ky},
          {"coulomb1_n", &p.coulomb1},
          {"coulomb2_n", &p.coulomb2},
          {"coulomb_y_n", &p.coulomb_y},
          {"friction_velocity_scale_m_per_s", &p.friction_velocity_scale}};
}

}  // namespace

GantryParameters read_gantry_parameters(JsonReader& g) {
  GantryParameters p;
  for (const auto& [key, field] : gantry_fields(p)) {
    const bool must_be_positive = std::string(key).find("_kg") != std::string::npos ||
                                  std::string(key).find("_m") == std::string(key).size() - 2 ||
                                  std::string(key) == "friction_velocity_scale_m_per_s";
    *field =
        g.number(key, *field, must_be_positive ? NumberRule::kPositive : NumberRule::kNonNegative);
  }
  g.finish();
  return p;
}

nlohmann::ordered_json gantry_parameters_json(const GantryParameters& parameters) {
  GantryParameters p = parameters;
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  for (const auto& [key, field] : gantry_fields(p)) j[key] = *field;
  return j;
}

GantryParameters load_gantry_parameters(const std::string& path) {
  const nlohmann::json doc = read_json_file(path);
  JsonReader r(doc, "", path);
  // A trial file without a gantry block runs the notes' assumptions: read (and check) it whole.
  if (!r.has("gantry") && r.has("controllers")) return load_gantry_scenario(path).plant;
  if (!r.has("gantry"))
    r.fail("gantry",
           "expected a `gantry` block (a gantry trial file or an identify-gantry result)");
  JsonReader g = r.object("gantry");
  return read_gantry_parameters(g);
}

SizeCheck check_gantry_scenario_size(const GantryScenario& s) {
  return check_trials_size(s.options, *s.trajectory, static_cast<int>(s.controllers.size()),
                           omp_get_max_threads());
}

GantryScenario load_gantry_scenario(const std::string& path) {
  return as_input_error(path, [&]() -> GantryScenario {
    const nlohmann::json doc = read_json_file(path);
    JsonReader r(doc, "", path);
    GantryScenario s;
    s.source_file = path;
    s.name = r.file_name("name", std::filesystem::path(path).stem().string());
    s.description = r.string("description", "");
    TrialOptions& o = s.options;
    o.sample_time_s = r.number("sample_time_s", o.sample_time_s, NumberRule::kPositive);
    if (const SizeCheck c = check_sample_time(o.sample_time_s); !c.ok()) {
      r.fail("sample_time_s", c.message);
    }
    o.substeps = read_count(r, "substeps", o.substeps);
    o.trials = read_count(r, "trials", o.trials);
    o.duration_s = r.number("duration_s", 0.0, NumberRule::kPositive);
    o.memory_limit_bytes =
        r.number("memory_limit_gib", kDefaultMemoryLimitGib, NumberRule::kPositive) * kBytesPerGib;
    o.seed =
        static_cast<std::uint64_t>(r.integer("seed", 1, 0, std::numeric_limits<long long>::max()));
    const std::string base = std::filesystem::path(path).parent_path().string();
    s.trajectory = read_trajectory(r.object("trajectory"), base.empty() ? "." : base);
    if (r.has("gantry")) {
      JsonReader g = r.object("gantry");
      s.plant = read_gantry_parameters(g);
    }
    if (r.has("actuators")) {
      JsonReader a = r.object("actuators");
      o.actuators.force_constant_n_per_v = a.number(
          "force_constant_n_per_v", o.actuators.force_constant_n_per_v, NumberRule::kPositive);
      o.actuators.command_limit_v =
          a.number("command_limit_v", o.actuators.command_limit_v, NumberRule::kPositive);
      o.actuators.peak_force_n =
          a.number("peak_force_n", o.actuators.peak_force_n, NumberRule::kPositive);
      a.finish();
    }
    if (r.has("sensor")) {
      JsonReader e = r.object("sensor");
      o.sensor.encoder_resolution_m =
          e.number("encoder_resolution_m", o.sensor.encoder_resolution_m, NumberRule::kNonNegative);
      o.sensor.noise_std_m =
          e.number("noise_std_m", o.sensor.noise_std_m, NumberRule::kNonNegative);
      o.sensor.velocity_filter_hz =
          e.number("velocity_filter_hz", o.sensor.velocity_filter_hz, NumberRule::kPositive);
      e.finish();
    }
    if (r.has("learning")) {
      JsonReader l = r.object("learning");
      const std::string law = l.string("law", "standard", {"standard", "as_published"});
      o.learning.law =
          law == "standard" ? LearningOptions::Law::kStandard : LearningOptions::Law::kAsPublished;
      o.learning.gain = l.number("gain", o.learning.gain, NumberRule::kNonNegative);
      o.learning.lead_samples =
          static_cast<int>(l.integer("lead_samples", o.learning.lead_samples, 0));
      o.learning.q_cutoff_hz =
          l.number("q_cutoff_hz", o.learning.q_cutoff_hz, NumberRule::kPositive);
      if (o.learning.q_cutoff_hz >= 0.5 / o.sample_time_s)
        l.fail("q_cutoff_hz", "must be below the Nyquist frequency");
      l.finish();
    }
    const nlohmann::json& list = r.array("controllers");
    if (list.empty()) r.fail("controllers", "expected at least one controller");
    for (std::size_t i = 0; i < list.size(); ++i) {
      JsonReader c(list[i], fmt::format("/controllers/{}", i), path);
      const std::string type_name = c.required_string("type", gantry_controller_types());
      const GantryControllerType type = gantry_controller_type(type_name);
      GantryControllerSpec spec{c.file_name("name", type_name), type,
                                GainVector(gantry_gain_specs(type))};
      const nlohmann::json* gains = nullptr;
      if (c.has("gains")) {
        c.object("gains");
        gains = &c.value().at("gains");
      }
      apply_gains(spec.gains, gains, c.pointer("gains"), path);
      c.finish();
      for (const GantryControllerSpec& other : s.controllers) {
        if (other.name == spec.name) c.fail("name", "controller names must be unique");
      }
      s.controllers.push_back(std::move(spec));
    }
    r.finish();
    if (const SizeCheck size = check_gantry_scenario_size(s); !size.ok()) {
      throw_size_error(size, doc, path, o.log_every);
    }
    if (const std::string err = validate(o, *s.trajectory); !err.empty())
      throw InputError(path, "", "", err);
    return s;
  });
}

nlohmann::ordered_json gantry_results_json(const GantryScenario& s,
                                           const std::vector<GantryRun>& runs,
                                           const nlohmann::ordered_json& context) {
  static const char* carriages[3] = {"x1", "x2", "y"};
  nlohmann::ordered_json jruns = nlohmann::ordered_json::array();
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const GantryRun& run = runs[i];
    nlohmann::ordered_json gains = nlohmann::ordered_json::object();
    const GainVector& g = s.controllers[i].gains;
    for (int k = 0; k < g.size(); ++k)
      gains[g.specs()[static_cast<std::size_t>(k)].name] = g.value(k);
    nlohmann::ordered_json trials = nlohmann::ordered_json::array();
    for (std::size_t t = 0; t < run.trials.size(); ++t) {
      const TrialMetrics& m = run.trials[t];
      nlohmann::ordered_json per = nlohmann::ordered_json::object();
      for (int c = 0; c < 3; ++c) {
        per[carriages[c]] = {{"rms_error_um", m.rms_error_m[c] * kUm},
                             {"max_abs_error_um", m.max_error_m[c] * kUm},
                             {"rms_sliding", m.rms_sliding[c]},
                             {"max_abs_sliding", m.max_sliding[c]},
                             {"final_gamma_v", m.final_gamma[c]}};
      }
      trials.push_back({{"trial", t + 1},
                        {"status", m.finite ? "completed" : "diverged"},
                        {"carriages", per},
                        {"rms_contour_error_um", m.rms_contour_error_m * kUm},
                        {"max_abs_contour_error_um", m.max_contour_error_m * kUm},
                        {"energy_mechanical_j", m.energy_mechanical_j},
                        {"command_energy_v2s", m.command_energy_v2s},
                        {"saturation_time_s", m.saturation_time_s}});
    }
    jruns.push_back({{"controller", run.controller},
                     {"controller_type", to_string(run.type)},
                     {"learning", uses_learning(run.type)},
                     {"gains", gains},
                     {"trials", trials}});
  }
  nlohmann::ordered_json ctx = context;
  ctx["seeds"] = {s.options.seed};
  const LearningOptions& l = s.options.learning;
  return {{"schema_version", kResultsSchemaVersion},
          {"kind", "trials"},
          {"context", ctx},
          {"scenario",
           {{"name", s.name},
            {"file", s.source_file},
            {"description", s.description},
            {"trajectory", std::string(s.trajectory->name())},
            {"sample_time_s", s.options.sample_time_s},
            {"trials", s.options.trials},
            {"learning",
             {{"law", l.law == LearningOptions::Law::kStandard ? "standard" : "as_published"},
              {"gain", l.gain},
              {"lead_samples", l.lead_samples},
              {"q_cutoff_hz", l.q_cutoff_hz}}}}},
          {"runs", jruns}};
}

}  // namespace feedtune
