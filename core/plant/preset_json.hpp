// Host-only: plant presets as JSON files (resources/plants/*.json), format "motorlab-plant".
//
//   {
//     "format": "motorlab-plant", "version": 1,
//     "name": "default",
//     "description": "the paper's rig",
//     "plant": { "R": 0.6, "L": 0.0015, "Ke": 0.504, ... }   // keys = PlantParams members
//   }
//
// Version 1: the rig's physics (R, L, Ke, J, b, tauC, wheelRadius, vSupply, deadBand,
// countsPerRev) must all be there; the disturbances and numerics (supplyResistance,
// loadTorque, encoderNoiseCounts, speedNoise, maxSubstep, seed) default to none / the defaults.
// A missing required key, a wrong type, a value out of range or an unknown key is an error
// naming it ("plant.R: expected a number, got a string", "plant.J: must be positive").
// Version 0 (no "format", the files before it) still loads: every key optional, a missing one
// keeps its default and an unknown one is ignored, each listed in the warnings.
#pragma once

#include <string>
#include <vector>

#include "core/common/expected.hpp"
#include "core/plant/plant.hpp"

namespace motorlab::plant {

struct Preset {
  std::string name;
  std::string description;
  PlantParams<double> params;
  std::vector<std::string>
      warnings;  // version 0: "plant.J: missing, default 0.05 kept", unknown keys
};

// The preset in a JSON text; fields a version 0 file leaves out keep the values of `defaults`.
[[nodiscard]] Expected<Preset> presetFromJson(const std::string& text,
                                              const PlantParams<double>& defaults = {});
// Reads a preset file; its errors start with the path (once).
[[nodiscard]] Expected<Preset> loadPreset(const std::string& path,
                                          const PlantParams<double>& defaults = {});

// The version 1 text of a preset (every field written), for saving.
std::string presetToJson(const Preset& preset);

}  // namespace motorlab::plant
