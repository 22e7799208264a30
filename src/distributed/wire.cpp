#include "distributed/wire.h"

// cereal (BSD-3, Debian libcereal-dev, header-only): a binary archive of the standard
// containers with the fields listed once per type below. A field added to one of these types
// must be added here too; the round-trip test compares every field a result document prints.
#include <cereal/archives/binary.hpp>
#include <cereal/types/common.hpp>  // enums (RunStatus)
#include <cereal/types/string.hpp>
#include <cereal/types/vector.hpp>

#include <sstream>
#include <stdexcept>

namespace feedtune {

template <class Archive>
void serialize(Archive& ar, ErrorStats& s) {
  ar(s.mean_abs, s.rms, s.max_abs);
}
template <class Archive>
void serialize(Archive& ar, SignalStats& s) {
  ar(s.name, s.rms, s.max_abs, s.final_value);
}
template <class Archive>
void serialize(Archive& ar, AxisEnergy& e) {
  ar(e.copper, e.mechanical, e.no_regen_mechanical, e.ideal, e.viscous, e.coulomb, e.disturbance,
     e.kinetic_change);
}
template <class Archive>
void serialize(Archive& ar, PlantEnergy& e) {
  ar(e.stored_change, e.internal_dissipation);
}
template <class Archive>
void serialize(Archive& ar, StepMetrics& s) {
  ar(s.move_m, s.rise_time_s, s.overshoot_percent, s.settling_time_2pct_s, s.settling_time_band_s,
     s.settled_2pct, s.settled_band, s.steady_state_error_m, s.max_following_error_m);
}
template <class Archive>
void serialize(Archive& ar, AxisMetrics& m) {
  ar(m.channel, m.tracking, m.convergence_time_s, m.convergence_band_m, m.energy,
     m.control_total_variation_n, m.control_hf_energy_n2s, m.peak_force_n, m.saturation_time_s,
     m.chatter_band_power_n2, m.has_step, m.step, m.has_loop, m.closed_loop_stable,
     m.sensitivity_peak_db, m.sensitivity_peak_hz, m.signals);
}
template <class Archive>
void serialize(Archive& ar, Spectrum& s) {
  ar(s.frequency_hz, s.density);
}
template <class Archive>
void serialize(Archive& ar, NamedSpectrum& s) {
  ar(s.signal, s.channel, s.unit, s.spectrum);
}
template <class Archive>
void serialize(Archive& ar, ReversalSpike& s) {
  ar(s.time_s, s.angle_deg, s.axis, s.peak_m, s.duration_s);
}
template <class Archive>
void serialize(Archive& ar, BallbarMetrics& b) {
  ar(b.circularity_m, b.min_radial_m, b.max_radial_m, b.mean_radial_m, b.spikes, b.angle_deg,
     b.radial_m);
}
template <class Archive>
void serialize(Archive& ar, ContourMetrics& m) {
  ar(m.exact, m.tangential, m.circular, m.convergence_time_s);
}
template <class Archive>
void serialize(Archive& ar, RunMetrics& m) {
  ar(m.samples, m.duration_s, m.axes, m.has_contour, m.contour, m.plant_energy, m.spectra,
     m.has_ballbar, m.ballbar);
}
template <class Archive>
void serialize(Archive& ar, TimeSeries& t) {
  ar(t.columns, t.values);
}
template <class Archive>
void serialize(Archive& ar, SimulationSummary& s) {
  ar(s.status, s.reason, s.end_time_s, s.metrics, s.log, s.wall_time_s, s.interrupted);
}
template <class Archive>
void serialize(Archive& ar, JobResult& r) {
  ar(r.index, r.failed, r.summary, r.trials);
}

namespace wire {

std::string encode(const JobResult& result) {
  std::ostringstream out(std::ios::binary);
  {
    cereal::BinaryOutputArchive archive(out);
    archive(const_cast<JobResult&>(result));  // cereal's serialize() takes non-const; it only reads
  }
  return std::move(out).str();
}

JobResult decode(const std::string& bytes) {
  std::istringstream in(bytes, std::ios::binary);
  JobResult result;
  try {
    cereal::BinaryInputArchive archive(in);
    archive(result);
  } catch (const cereal::Exception& e) {
    throw std::runtime_error(std::string("a job result message could not be read: ") + e.what());
  }
  return result;
}

}  // namespace wire
}  // namespace feedtune
