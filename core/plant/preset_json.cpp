#include "core/plant/preset_json.hpp"

#include <charconv>
#include <cstdint>
#include <limits>
#include <string_view>

#include "core/common/json_file.hpp"

namespace motorlab::plant {

namespace {

using json_file::Json;

constexpr const char* kFormat = "motorlab-plant";
constexpr int kVersion = 1;

struct RealField {
  std::string_view key;
  double PlantParams<double>::*member;
  bool required;  // in version 1
};

constexpr RealField kRealFields[] = {
    {"R", &PlantParams<double>::R, true},
    {"L", &PlantParams<double>::L, true},
    {"Ke", &PlantParams<double>::Ke, true},
    {"J", &PlantParams<double>::J, true},
    {"b", &PlantParams<double>::b, true},
    {"tauC", &PlantParams<double>::tauC, true},
    {"wheelRadius", &PlantParams<double>::wheelRadius, true},
    {"vSupply", &PlantParams<double>::vSupply, true},
    {"deadBand", &PlantParams<double>::deadBand, true},
    {"supplyResistance", &PlantParams<double>::supplyResistance, false},
    {"loadTorque", &PlantParams<double>::loadTorque, false},
    {"encoderNoiseCounts", &PlantParams<double>::encoderNoiseCounts, false},
    {"speedNoise", &PlantParams<double>::speedNoise, false},
    {"maxSubstep", &PlantParams<double>::maxSubstep, false},
    {"currentSenseGain", &PlantParams<double>::currentSenseGain, false},
    {"currentSenseOffset", &PlantParams<double>::currentSenseOffset, false},
    {"currentSenseNoise", &PlantParams<double>::currentSenseNoise, false},
    {"supplySenseRatio", &PlantParams<double>::supplySenseRatio, false},
    {"supplySenseNoise", &PlantParams<double>::supplySenseNoise, false},
};
constexpr std::string_view kCountsKey = "countsPerRev";
constexpr std::string_view kSeedKey = "seed";
// Every key a version-1 "plant" object may hold: the real fields, then the two integers.
const std::vector<std::string_view> kPlantKeys = [] {
  std::vector<std::string_view> keys;
  for (const RealField& f : kRealFields) keys.push_back(f.key);
  keys.push_back(kCountsKey);
  keys.push_back(kSeedKey);
  return keys;
}();

std::string numberText(double v) {
  char buf[32];
  return std::string(buf, std::to_chars(buf, buf + sizeof buf, v).ptr);
}

}  // namespace

namespace {

Expected<Preset> presetFromDocument(const Json& doc, const PlantParams<double>& defaults) {
  json_file::Problem problem;
  const json_file::Node root(doc, problem);
  if (!doc.is_object()) return makeError(ErrorCode::kParse, "a plant preset must be a JSON object");
  // Version 0 files have no "format"; from version 1 on it is required.
  const int version = root.has("format") ? json_file::formatVersion(root, kFormat, kVersion) : 0;
  Preset preset;
  preset.params = defaults;
  const auto optional = [&](const json_file::Node& n, const std::string& fallback) {
    if (n.absent())
      preset.warnings.push_back(n.path() + ": missing, default " + fallback + " kept");
  };
  if (version >= 1) {
    root.onlyKeys({"format", "version", "name", "description", "plant"});
  } else {
    for (const std::string& key : root.unknownKeys({"name", "description", "plant"})) {
      preset.warnings.push_back(key + ": unknown key, ignored");
    }
  }
  preset.name = root.find("name").string();
  preset.description = root.find("description").string();
  const json_file::Node section = root.get("plant");
  if (problem.ok() && !section.json()->is_object())
    section.fail("expected an object, got " + json_file::typeName(*section.json()));
  if (version >= 1) {
    section.onlyKeys(kPlantKeys);
  } else {
    for (const std::string& key : section.unknownKeys(kPlantKeys)) {
      preset.warnings.push_back(key + ": unknown key, ignored");
    }
  }

  PlantParams<double>& p = preset.params;
  for (const RealField& f : kRealFields) {
    const json_file::Node n = version >= 1 && f.required ? section.get(f.key) : section.find(f.key);
    if (version == 0) optional(n, numberText(p.*f.member));
    p.*f.member = n.number({}, p.*f.member);
  }
  const json_file::Node counts = version >= 1 ? section.get(kCountsKey) : section.find(kCountsKey);
  if (version == 0) optional(counts, std::to_string(p.countsPerRev));
  p.countsPerRev = static_cast<std::int32_t>(
      counts.integer(1, std::numeric_limits<std::int32_t>::max(), p.countsPerRev));
  const json_file::Node seed = section.find(kSeedKey);
  if (version == 0) optional(seed, std::to_string(p.seed));
  p.seed = static_cast<std::uint32_t>(
      seed.integer(0, std::numeric_limits<std::uint32_t>::max(), p.seed));
  if (!problem.ok()) return makeError(ErrorCode::kParse, problem.message);

  // Range checks; the Status message already names the field ("plant.J: must be positive").
  if (const Status s = validate(p); !s.ok()) return makeError(s.code, s.message);
  if (version == 0)
    preset.warnings.push_back(
        "version 0 preset (no \"format\"): save it again to bring it up to version 1");
  return preset;
}

}  // namespace

Expected<Preset> presetFromJson(const std::string& text, const PlantParams<double>& defaults) {
  const auto doc = json_file::parse(text);
  if (!doc.ok()) return doc.error();
  return presetFromDocument(doc.value(), defaults);
}

Expected<Preset> loadPreset(const std::string& path, const PlantParams<double>& defaults) {
  const auto doc = json_file::readFile(path);
  Expected<Preset> preset =
      doc.ok() ? presetFromDocument(doc.value(), defaults) : Expected<Preset>(doc.error());
  if (!preset.ok()) return makeError(preset.error().code, path + ": " + preset.error().message);
  return preset;
}

std::string presetToJson(const Preset& preset) {
  Json section = Json::object();
  for (const RealField& f : kRealFields) section[std::string(f.key)] = preset.params.*f.member;
  section[std::string(kCountsKey)] = preset.params.countsPerRev;
  section[std::string(kSeedKey)] = preset.params.seed;
  return json_file::dump(Json{{"format", kFormat},
                              {"version", kVersion},
                              {"name", preset.name},
                              {"description", preset.description},
                              {"plant", std::move(section)}});
}

}  // namespace motorlab::plant
