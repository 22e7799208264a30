#include "plant/plant.h"

namespace feedtune {

void Plant::advance_lanes(std::span<const PlantLane> lanes, double sample_time_s,
                          int substeps) const {
  for (const PlantLane& lane : lanes) {
    lane.plant->advance(*lane.state, lane.force, lane.disturbance, sample_time_s, substeps,
                        lane.energy, *lane.plant_energy);
  }
}

}  // namespace feedtune
