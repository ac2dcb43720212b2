#include "core/plant/preset_json.hpp"

#include <cstdint>
#include <limits>
#include <string_view>

namespace motorlab::plant {

namespace {

struct RealField {
  std::string_view key;
  double PlantParams<double>::*member;
};

constexpr RealField kRealFields[] = {
    {"R", &PlantParams<double>::R},
    {"L", &PlantParams<double>::L},
    {"Ke", &PlantParams<double>::Ke},
    {"J", &PlantParams<double>::J},
    {"b", &PlantParams<double>::b},
    {"tauC", &PlantParams<double>::tauC},
    {"wheelRadius", &PlantParams<double>::wheelRadius},
    {"vSupply", &PlantParams<double>::vSupply},
    {"deadBand", &PlantParams<double>::deadBand},
    {"supplyResistance", &PlantParams<double>::supplyResistance},
    {"loadTorque", &PlantParams<double>::loadTorque},
    {"encoderNoiseCounts", &PlantParams<double>::encoderNoiseCounts},
    {"speedNoise", &PlantParams<double>::speedNoise},
    {"maxSubstep", &PlantParams<double>::maxSubstep},
    {"currentSenseGain", &PlantParams<double>::currentSenseGain},
    {"currentSenseOffset", &PlantParams<double>::currentSenseOffset},
    {"currentSenseNoise", &PlantParams<double>::currentSenseNoise},
    {"supplySenseRatio", &PlantParams<double>::supplySenseRatio},
    {"supplySenseNoise", &PlantParams<double>::supplySenseNoise},
};
constexpr std::string_view kCountsKey = "countsPerRev";
constexpr std::string_view kSeedKey = "seed";
constexpr std::string_view kSection = "plant";

std::vector<std::string_view> knownKeys() {
  std::vector<std::string_view> keys;
  for (const RealField& f : kRealFields) keys.push_back(f.key);
  keys.push_back(kCountsKey);
  keys.push_back(kSeedKey);
  return keys;
}

std::string missing(const json::Node& section, std::string_view key, const std::string& value) {
  return section.path() + "." + std::string(key) + ": missing, default " + value + " kept";
}

}  // namespace

json::Expected<Preset> presetFromJson(const json::Value& doc, const PlantParams<double>& defaults) {
  const json::Node root(doc);
  if (!doc.isObject()) return root.error("a plant preset must be a JSON object");
  Preset preset;
  preset.params = defaults;
  if (root.has("name")) {
    auto name = root.string("name");
    if (!name.ok()) return name.error();
    preset.name = name.value();
  }
  if (root.has("description")) {
    auto description = root.string("description");
    if (!description.ok()) return description.error();
    preset.description = description.value();
  }
  for (const std::string& key : root.unknownKeys({"name", "description", kSection})) {
    preset.warnings.push_back(key + ": unknown key, ignored");
  }
  auto sectionResult = root.get(kSection);
  if (!sectionResult.ok()) return sectionResult.error();  // "plant: missing"
  const json::Node section = sectionResult.value();
  if (!section.value().isObject()) {
    return section.error(std::string("expected an object, got ") +
                         json::typeName(section.value().type()));
  }

  PlantParams<double>& p = preset.params;
  for (const RealField& f : kRealFields) {
    if (!section.has(f.key)) {
      preset.warnings.push_back(missing(section, f.key, json::formatNumber(p.*f.member)));
      continue;
    }
    auto x = section.number(f.key);
    if (!x.ok()) return x.error();
    p.*f.member = x.value();
  }
  if (section.has(kCountsKey)) {
    auto n = section.integer(kCountsKey);
    if (!n.ok()) return n.error();
    if (n.value() <= 0 || n.value() > std::numeric_limits<std::int32_t>::max()) {
      return section.get(kCountsKey).value().error("must be a positive 32-bit integer");
    }
    p.countsPerRev = static_cast<std::int32_t>(n.value());
  } else {
    preset.warnings.push_back(missing(section, kCountsKey, std::to_string(p.countsPerRev)));
  }
  if (section.has(kSeedKey)) {
    auto n = section.integer(kSeedKey);
    if (!n.ok()) return n.error();
    if (n.value() < 0 || n.value() > std::numeric_limits<std::uint32_t>::max()) {
      return section.get(kSeedKey).value().error("must be an integer in [0, 2^32)");
    }
    p.seed = static_cast<std::uint32_t>(n.value());
  } else {
    preset.warnings.push_back(missing(section, kSeedKey, std::to_string(p.seed)));
  }
  for (const std::string& key : section.unknownKeys(knownKeys())) {
    preset.warnings.push_back(key + ": unknown key, ignored");
  }

  // Range checks; the Status message already names the field ("plant.J: must be positive").
  if (const Status s = validate(p); !s.ok()) return json::Error{s.message, {}, 0, 0, {}};
  return preset;
}

json::Expected<Preset> loadPreset(const std::string& path, const PlantParams<double>& defaults) {
  auto doc = json::parseFile(path);
  if (!doc.ok()) return doc.error();
  auto preset = presetFromJson(doc.value(), defaults);
  if (!preset.ok()) {
    json::Error e = preset.error();
    e.source = path;
    return e;
  }
  return preset;
}

json::Value presetToJson(const Preset& preset) {
  json::Value doc = json::Value::object();
  doc.set("name", preset.name);
  doc.set("description", preset.description);
  json::Value section = json::Value::object();
  for (const RealField& f : kRealFields) section.set(f.key, preset.params.*f.member);
  section.set(kCountsKey, static_cast<double>(preset.params.countsPerRev));
  section.set(kSeedKey, static_cast<double>(preset.params.seed));
  doc.set(kSection, std::move(section));
  return doc;
}

}  // namespace motorlab::plant
