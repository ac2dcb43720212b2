// Host-only: plant presets as JSON files (resources/plants/*.json).
//
//   {
//     "name": "default",
//     "description": "the paper's rig",
//     "plant": { "R": 0.6, "L": 0.0015, "Ke": 0.504, ... }   // keys = PlantParams members
//   }
//
// Every key of "plant" is optional: a missing one keeps its default and is listed in the
// warnings, as is an unknown key (a typo would otherwise pass silently). A field of the wrong
// type or outside its range is an error naming it ("plant.R: expected a number, got a string",
// "plant.J: must be positive").
#pragma once

#include <string>
#include <vector>

#include "core/common/json/json.hpp"
#include "core/plant/plant.hpp"

namespace motorlab::plant {

struct Preset {
  std::string name;
  std::string description;
  PlantParams<double> params;
  std::vector<std::string> warnings;  // "plant.J: missing, default 0.05 kept", unknown keys
};

// The preset in a parsed document; fields absent from it keep the values of `defaults`.
[[nodiscard]] json::Expected<Preset> presetFromJson(const json::Value& doc,
                                                    const PlantParams<double>& defaults = {});
// Reads and parses a preset file; parse errors name the file, line and column.
[[nodiscard]] json::Expected<Preset> loadPreset(const std::string& path,
                                                const PlantParams<double>& defaults = {});

// The document for a preset (every field written), for saving.
json::Value presetToJson(const Preset& preset);

}  // namespace motorlab::plant
