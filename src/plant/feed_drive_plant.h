#pragma once
// The feed drive (feed_drive.h) as an engine plant: independent axes, channel i = axis i, the
// end effector at (q_x, q_y).

#include "plant/plant.h"

namespace feedtune {

class FeedDrivePlant final : public Plant {
 public:
  explicit FeedDrivePlant(FeedDrive drive);

  const FeedDrive& drive() const { return drive_; }

  std::string model() const override { return "feed_drive"; }
  int channels() const override { return drive_.axis_count(); }
  std::string channel_name(int channel) const override;
  const FeedDrive& channel_models() const override { return drive_; }
  std::string validate(double substep_s) const override;
  void channel_references(const PathSample& path, AxisReference* out) const override;
  PlantState rest_state(const double* positions) const override;
  void channel_kinematics(const PlantState& x, const double* force,
                          const AxisDisturbance* disturbance, AxisMeasurement* out,
                          bool acceleration = true) const override;
  bool planar() const override { return drive_.axis_count() >= 2; }
  Eigen::Vector2d contour_point(const PlantState& x) const override;
  void advance(PlantState& x, const double* force, const AxisDisturbance* disturbance,
               double sample_time_s, int substeps, AxisEnergy* energy,
               PlantEnergy& plant) const override;
  void ideal_forces(const AxisReference* reference, const AxisDisturbance* disturbance,
                    double* force) const override;
  double stored_energy(const PlantState& x, const AxisDisturbance* disturbance) const override;
  void channel_kinetic_change(const PlantState& x, const AxisDisturbance* disturbance,
                              AxisEnergy* energy) const override;
  std::vector<std::string> state_names() const override { return {}; }
  void state_values(const PlantState&, double*) const override {}
  PlantPtr with_mismatch(const ParameterMismatch& mismatch,
                         const std::vector<int>& channels) const override;

 private:
  FeedDrive drive_;
};

/// The drive of a feed-drive plant. Throws std::invalid_argument for another model.
const FeedDrive& as_feed_drive(const Plant& plant);

}  // namespace feedtune
