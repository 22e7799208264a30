#include "io/gantry_json.h"

#include "io/json_reader.h"
#include "io/scenario_json.h"

#include <fmt/format.h>

#include <filesystem>
#include <limits>

namespace feedtune {

namespace {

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
  return as_input_error(path, [&]() -> GantryParameters {
    const nlohmann::json doc = read_json_file(path);
    JsonReader r(doc, "", path);
    if (r.has("gantry")) {
      JsonReader g = r.object("gantry");
      return read_gantry_parameters(g);
    }
    // A gantry scenario: read (and check) it whole, its nominal gantry is the one.
    const nlohmann::json* plant = doc.is_object() && doc.contains("plant") ? &doc["plant"] : nullptr;
    if (plant && plant->is_object() && plant->value("model", "") == "gantry") {
      const Scenario s = load_scenario(path);
      return dynamic_cast<const GantryPlant&>(*s.nominal).parameters();
    }
    r.fail("gantry",
           "expected a `gantry` block (an identify-gantry result) or a gantry scenario (plant "
           "model \"gantry\")");
  });
}

nlohmann::ordered_json gantry_plant_json(const GantryPlant& plant) {
  return {{"model", "gantry"},
          {"gantry", gantry_parameters_json(plant.parameters())},
          {"force_constant_n_per_v", plant.motor().force_constant},
          {"resistance_ohm", plant.motor().resistance}};
}

}  // namespace feedtune
