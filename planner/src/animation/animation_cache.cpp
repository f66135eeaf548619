#include "animation/animation_cache.h"

#include <keylight/camera_paths/json_file.h>
#include <keylight/planner/key_objective.h>
#include <keylight/render/atomic_file.h>

#include <cstdio>
#include <fstream>
#include <stdexcept>

namespace keylight::animation_cache {

namespace fs = std::filesystem;

std::string hex(std::uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

std::string frameName(int frame) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%04d", frame);
  return buf;
}

// A cache entry that cannot be read is a miss, never an error: the work is redone.
std::optional<nlohmann::json> readJsonQuietly(const fs::path& file) {
  try {
    return readJsonFile(file, "cache entry");
  } catch (const std::runtime_error&) {
    return std::nullopt;
  }
}

// Every plan setting that changes a view's key landscape or its accessory lights, the
// objective's readings and the accessory searches' options resolved.
void addPlanSettings(Fingerprint& f, const PlanSettings& p) {
  f.add(static_cast<int>(p.mode)).add(p.key_n).add(p.accessory_n).add(p.coarse_n).add(p.whole_slice);
  f.add(static_cast<int>(p.basis_layout)).add(p.basis_aperture).add(p.accurate_check).add(p.accurate_climb);
  f.add(p.check_separation).add(p.check_rounds).add(p.view_size).add(p.phases).add(p.light_volume);
  f.add(p.check_on_basis_grid).add(p.normal_table_size).add(p.view_sample_step);
  f.add(static_cast<int>(p.accessory_mode.value_or(p.mode)));
  const KeyObjectiveOptions o = p.objectiveOptions();
  f.add(o.alpha).add(static_cast<int>(o.jnd)).add(o.local.gate_attached_shadow).add(o.local.tangent_plane);
  f.add(o.local.silhouette_min_cos)
      .add(o.contour_min_contrast)
      .add(o.min_shadow_length_px)
      .add(o.require_visible_caster);
  f.add(o.caster_depth_tolerance_voxels).add(o.caster_thickness_voxels).add(static_cast<int>(o.caster_search));
  f.add(o.fisher_guard).add(static_cast<int>(o.shadow_amount)).add(o.shadow_amount_n0_per_sqrt_px);
  f.add(o.aerial_clamp).add(o.aerial_translucent_only).add(o.aerial_fisher_guard);
  const AccessoryOptions& a = p.accessory_options;
  f.add(a.fill_intensities.size());
  for (double v : a.fill_intensities) f.add(v);
  f.add(a.detail_intensities.size());
  for (double v : a.detail_intensities) f.add(v);
  f.add(a.min_gain).add(a.min_strength).add(a.max_fill_lights).add(a.max_detail_lights).add(a.shadow_threshold);
  f.add(a.ratio_threshold).add(static_cast<int>(a.fill_perceptibility_scope));
}
std::string sliceKey(const SceneData& data, const AnimationSettings& s) {
  Fingerprint f;
  f.add(std::string("keylight-slice-v2")).add(kKeyObjectiveRevision).add(data.fingerprint);
  addPlanSettings(f, s.plan);
  return hex(f.value());
}
std::string accessoryKey(const SceneData& data, const AnimationSettings& s, const Light& key) {
  Fingerprint f;
  f.add(std::string("keylight-accessory-v3")).add(kKeyObjectiveRevision).add(data.fingerprint);
  addPlanSettings(f, s.plan);
  f.add(key.direction.lon).add(key.direction.lat).add(key.intensity);
  return hex(f.value());
}

std::optional<std::vector<float>> loadCachedSlice(const fs::path& dir, int frame, const std::string& key,
                                                  const Camera& camera, std::size_t nodes) {
  const auto header = readJsonQuietly(dir / (frameName(frame) + ".json"));
  if (!header || header->value("key", std::string()) != key || !header->contains("camera") ||
      (*header)["camera"] != cameraToJson(camera))
    return std::nullopt;
  std::vector<float> values(nodes);
  std::FILE* f = std::fopen((dir / (frameName(frame) + ".raw")).c_str(), "rb");
  if (!f) return std::nullopt;
  const std::size_t got = std::fread(values.data(), sizeof(float), nodes, f);
  const bool extra = std::fgetc(f) != EOF;
  std::fclose(f);
  if (got != nodes || extra) return std::nullopt;
  return values;
}

// Data first, header second: a header names a complete data file or none at all.
void storeCachedSlice(const fs::path& dir, int frame, const std::string& key, const Camera& camera,
                      const std::vector<float>& values) {
  const fs::path raw = dir / (frameName(frame) + ".raw");
  writeFileAtomically(raw, [&](const fs::path& tmp) {
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    const bool ok = f && std::fwrite(values.data(), sizeof(float), values.size(), f) == values.size();
    if (f && std::fclose(f) != 0) throw std::runtime_error(raw.string() + ": cannot write");
    if (!ok) throw std::runtime_error(raw.string() + ": cannot write");
  });
  writeTextFileAtomically(
      dir / (frameName(frame) + ".json"),
      nlohmann::json{{"key", key}, {"frame", frame}, {"camera", cameraToJson(camera)}}.dump() + "\n");
}

namespace {

nlohmann::json accessoryToJson(const AccessoryResult& r) {
  auto steps = [](const std::vector<AccessoryStep>& v) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& s : v) {
      nlohmann::json j = lightToJson(s.light);
      // Exact radians as well: the degrees of lightToJson would not round-trip bitwise.
      j["lon_rad"] = s.light.direction.lon;
      j["lat_rad"] = s.light.direction.lat;
      j["strength"] = s.terms.strength;
      j["perceptibility"] = s.terms.perceptibility;
      j["value"] = s.terms.value;
      a.push_back(std::move(j));
    }
    return a;
  };
  return {{"fills", steps(r.fills)}, {"details", steps(r.details)}};
}

AccessoryResult accessoryFromJson(const nlohmann::json& j) {
  auto steps = [](const nlohmann::json& a) {
    std::vector<AccessoryStep> v;
    for (const auto& e : a) {
      AccessoryStep s;
      s.light = lightFromJson(e, "accessory cache");
      s.light.direction = {e.at("lon_rad").get<double>(), e.at("lat_rad").get<double>()};
      s.terms.strength = e.at("strength").get<double>();
      s.terms.perceptibility = e.at("perceptibility").get<double>();
      s.terms.value = e.at("value").get<double>();
      v.push_back(s);
    }
    return v;
  };
  AccessoryResult r;
  r.fills = steps(j.at("fills"));
  r.details = steps(j.at("details"));
  return r;
}

}  // namespace

std::optional<AccessoryResult> loadCachedAccessories(const fs::path& file, const std::string& key,
                                                     const Camera& camera) {
  if (file.empty()) return std::nullopt;
  const auto cached = readJsonQuietly(file);
  if (!cached || cached->value("key", std::string()) != key || !cached->contains("camera") ||
      (*cached)["camera"] != cameraToJson(camera))
    return std::nullopt;
  try {
    return accessoryFromJson(*cached);
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

void storeCachedAccessories(const fs::path& file, const std::string& key, const Camera& camera,
                            const AccessoryResult& result) {
  nlohmann::json j = accessoryToJson(result);
  j["key"] = key;
  j["camera"] = cameraToJson(camera);
  writeTextFileAtomically(file, j.dump() + "\n");
}

PlannedLight planned(const AccessoryStep& s) { return PlannedLight{s.light, s.terms.strength, s.terms.perceptibility}; }

std::string continuityName(Continuity c) { return c == Continuity::C1 ? "c1" : "c2"; }

}  // namespace keylight::animation_cache
