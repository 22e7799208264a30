#include "controller/registry.h"

#include "controller/iterative_smc.h"
#include "controller/pid.h"
#include "controller/recursive_terminal_smc.h"

#include <fmt/format.h>

#include <functional>
#include <stdexcept>

namespace feedtune {

namespace {

struct Registration {
  std::string type;
  std::function<std::vector<GainSpec>()> specs;
  std::function<ControllerPtr(const GainVector&, const FeedDrive&, double)> make;
};

Registration iterative_smc(std::string type, IterativeSmc::Variant v) {
  return Registration{std::move(type), [v] { return IterativeSmc::gain_specs(v); },
                      [v](const GainVector& g, const FeedDrive& n, double ts) -> ControllerPtr {
                        return std::make_shared<const IterativeSmc>(v, g, n, ts);
                      }};
}

template <typename C>
Registration registration(std::string type) {
  return Registration{std::move(type), &C::gain_specs,
                      [](const GainVector& g, const FeedDrive& n, double ts) -> ControllerPtr {
                        return std::make_shared<const C>(g, n, ts);
                      }};
}

const std::vector<Registration>& registry() {
  static const std::vector<Registration> r = {
      registration<PdFeedforwardController>("pd"),
      registration<PidController>("pid"),
      Registration{"so_rtsm",
                   [] { return RecursiveTerminalSmc::gain_specs(RecursiveTerminalSmc::Variant::kSoRtsm); },
                   [](const GainVector& g, const FeedDrive& n, double ts) -> ControllerPtr {
                     return std::make_shared<const RecursiveTerminalSmc>(
                         RecursiveTerminalSmc::Variant::kSoRtsm, g, n, ts);
                   }},
      Registration{"artsm",
                   [] { return RecursiveTerminalSmc::gain_specs(RecursiveTerminalSmc::Variant::kProposed); },
                   [](const GainVector& g, const FeedDrive& n, double ts) -> ControllerPtr {
                     return std::make_shared<const RecursiveTerminalSmc>(
                         RecursiveTerminalSmc::Variant::kProposed, g, n, ts);
                   }},
      iterative_smc("gismc", IterativeSmc::Variant::kGlobalIterative),
      iterative_smc("modified_adaptive_smc", IterativeSmc::Variant::kModifiedAdaptive),
      iterative_smc("smc_learning", IterativeSmc::Variant::kTraditional),
  };
  return r;
}

const Registration& find(std::string_view type) {
  for (const Registration& r : registry()) {
    if (r.type == type) return r;
  }
  throw std::invalid_argument(fmt::format("unknown controller type '{}' (known: {})", type,
                                          fmt::join(controller_types(), ", ")));
}

}  // namespace

std::vector<std::string> controller_types() {
  std::vector<std::string> types;
  for (const Registration& r : registry()) types.push_back(r.type);
  return types;
}

std::vector<GainSpec> controller_gain_specs(std::string_view type) { return find(type).specs(); }

ControllerPtr make_controller(std::string_view type, const GainVector& gains,
                              const FeedDrive& nominal, double sample_time) {
  return find(type).make(gains, nominal, sample_time);
}

}  // namespace feedtune
