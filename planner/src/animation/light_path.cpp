#include <keylight/camera_paths/json_file.h>
#include <keylight/planner/light_path.h>

#include <keylight/camera_paths/camera_path.h>
#include <keylight/render/atomic_file.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <stdexcept>

namespace keylight {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = 180.0 / std::numbers::pi;

[[noreturn]] void fail(const std::string& source, const std::string& problem) {
  throw std::runtime_error(source + ": " + problem);
}

int gridLevel(const SphericalGrid& grid) {
  return static_cast<int>(std::lround(std::log2(std::numbers::pi / grid.step)));
}

nlohmann::json gridToJson(const SphericalGrid& grid) {
  return {{"lon_min_deg", grid.lon_min * kDeg},
          {"lon_max_deg", grid.lon_max * kDeg},
          {"lat_min_deg", grid.lat_min * kDeg},
          {"lat_max_deg", grid.lat_max * kDeg},
          {"n", gridLevel(grid)},
          {"step_deg", grid.step * kDeg},
          {"lon_wraps", grid.lon_wraps},
          {"lon_count", grid.lon_count},
          {"lat_count", grid.lat_count},
          {"layout", "value[lat_index * lon_count + lon_index]"}};
}

// An integer field in [lo, hi]: JSON's numbers may be fractional or far outside int.
int intIn(const nlohmann::json& j, const char* key, long long lo, long long hi, const std::string& source) {
  const auto& v = j.at(key);
  if (!v.is_number_integer() || v.get<long long>() < lo || v.get<long long>() > hi)
    fail(source, std::string("\"") + key + "\" must be an integer in [" + std::to_string(lo) + ", " +
                     std::to_string(hi) + "], got " + v.dump());
  return static_cast<int>(v.get<long long>());
}

SphericalGrid gridFromJson(const nlohmann::json& j, const std::string& source) {
  SphericalGrid grid;
  try {
    grid = makeGrid(j.at("lon_min_deg").get<double>() / kDeg, j.at("lon_max_deg").get<double>() / kDeg,
                    j.at("lat_min_deg").get<double>() / kDeg, j.at("lat_max_deg").get<double>() / kDeg,
                    intIn(j, "n", 0, 12, source), j.at("lon_wraps").get<bool>());
  } catch (const std::runtime_error&) {
    throw;
  } catch (const std::exception& e) {
    fail(source, std::string("bad grid: ") + jsonErrorText(e));
  }
  // j is const: at(), never operator[], which is undefined for a missing key.
  if (j.contains("lon_count") && (intIn(j, "lon_count", 0, 1 << 14, source) != grid.lon_count ||
                                  intIn(j, "lat_count", 0, 1 << 14, source) != grid.lat_count))
    fail(source, "grid counts do not match its bounds and level");
  return grid;
}

nlohmann::json vec3ToJson(const glm::dvec3& v) { return nlohmann::json::array({v.x, v.y, v.z}); }
glm::dvec3 vec3FromJson(const nlohmann::json& j) {
  return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()};
}
nlohmann::json lonLatToJson(LonLat d) { return {{"longitude", d.lon * kDeg}, {"latitude", d.lat * kDeg}}; }
LonLat lonLatFromJson(const nlohmann::json& j) {
  return {j.at("longitude").get<double>() / kDeg, j.at("latitude").get<double>() / kDeg};
}

nlohmann::json plannedToJson(const PlannedLight& p) {
  nlohmann::json j = lightToJson(p.light);
  j["strength"] = p.strength;
  j["perceptibility"] = p.perceptibility;
  return j;
}
PlannedLight plannedFromJson(const nlohmann::json& j, const std::string& source) {
  PlannedLight p;
  p.light = lightFromJson(j, source);
  p.strength = j.value("strength", 0.0);
  p.perceptibility = j.value("perceptibility", 0.0);
  return p;
}

}  // namespace

void writeSearchVolume(const fs::path& prefix, const SearchVolume& volume) {
  const std::size_t expected = static_cast<std::size_t>(volume.frame_count) * volume.grid.size();
  if (volume.value.size() != expected)
    throw std::invalid_argument("writeSearchVolume: " + std::to_string(volume.value.size()) + " values for " +
                                std::to_string(expected) + " nodes");
  const fs::path raw = fs::path(prefix.string() + ".raw"), header = fs::path(prefix.string() + ".json");
  writeFileAtomically(raw, [&](const fs::path& tmp) {
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    const bool ok = f && std::fwrite(volume.value.data(), sizeof(float), volume.value.size(), f) == volume.value.size();
    if (f && std::fclose(f) != 0) throw std::runtime_error(raw.string() + ": cannot write");
    if (!ok) throw std::runtime_error(raw.string() + ": cannot write");
  });
  const nlohmann::json j = {{"format", "keylight-search-volume"},
                            {"version", 1},
                            {"data_file", raw.filename().string()},
                            {"type", "float32"},
                            {"endian", "little"},
                            {"layout", "value[(frame * lat_count + lat_index) * lon_count + lon_index]"},
                            {"first_frame", volume.first_frame},
                            {"frame_count", volume.frame_count},
                            {"grid", gridToJson(volume.grid)}};
  writeTextFileAtomically(header, j.dump(1) + "\n");
}

SearchVolume readSearchVolume(const fs::path& header_file) {
  const std::string source = header_file.string();
  const nlohmann::json j = readJsonFile(header_file, "search volume");
  SearchVolume volume;
  fs::path raw;
  try {
    if (j.at("format").get<std::string>() != "keylight-search-volume") fail(source, "not a keylight search volume");
    if (j.at("type").get<std::string>() != "float32" || j.at("endian").get<std::string>() != "little")
      fail(source, "only little-endian float32 data is supported");
    volume.grid = gridFromJson(j.at("grid"), source);
    volume.first_frame = intIn(j, "first_frame", 0, kMaxPathFrames - 1, source);
    volume.frame_count = intIn(j, "frame_count", 0, kMaxPathFrames, source);
    raw = header_file.parent_path() / j.at("data_file").get<std::string>();
  } catch (const nlohmann::json::exception& e) {
    fail(source, std::string("bad header: ") + jsonErrorText(e));
  }
  if (volume.frame_count < 0) fail(source, "negative frame_count");
  const std::size_t count = static_cast<std::size_t>(volume.frame_count) * volume.grid.size();
  // The data file's size first, so that a header's frame_count never allocates alone.
  std::error_code ec;
  const auto bytes = fs::file_size(raw, ec);
  if (ec) fail(raw.string(), "cannot open (named by " + source + "): " + ec.message());
  if (bytes != count * sizeof(float))
    fail(raw.string(), "holds " + std::to_string(bytes) + " bytes, but " + source + " says " +
                           std::to_string(volume.frame_count) + " frames of " + std::to_string(volume.grid.size()) +
                           " float32 (" + std::to_string(count * sizeof(float)) + " bytes)");
  volume.value.resize(count);
  std::FILE* f = std::fopen(raw.c_str(), "rb");
  if (!f) fail(raw.string(), "cannot open (named by " + source + ")");
  const std::size_t got = std::fread(volume.value.data(), sizeof(float), count, f);
  const bool extra = std::fgetc(f) != EOF;
  std::fclose(f);
  if (got != count)
    fail(raw.string(), "truncated: " + std::to_string(got) + " of " + std::to_string(count) + " floats");
  if (extra) fail(raw.string(), "longer than its header says (" + std::to_string(count) + " floats)");
  return volume;
}

nlohmann::json lightPathToJson(const LightPath& path) {
  nlohmann::json frames = nlohmann::json::array();
  for (const LightPathFrame& f : path.frames) {
    nlohmann::json fills = nlohmann::json::array(), details = nlohmann::json::array();
    for (const auto& p : f.fills) fills.push_back(plannedToJson(p));
    for (const auto& p : f.details) details.push_back(plannedToJson(p));
    nlohmann::json key = lonLatToJson(f.key);
    key["world"] = vec3ToJson(f.key_world);
    key["value"] = f.key_value_smoothed;
    key["node"] = f.key_node;
    key["node_direction"] = lonLatToJson(f.key_node_direction);
    key["node_value"] = f.key_value;
    nlohmann::json optimum = lonLatToJson(f.optimum);
    optimum["world"] = vec3ToJson(f.optimum_world);
    optimum["value"] = f.optimum_value;
    optimum["node"] = f.optimum_node;
    frames.push_back({{"frame", f.frame},
                      {"time", f.time_s},
                      {"camera", cameraToJson(f.camera)},
                      {"key", std::move(key)},
                      {"optimum", std::move(optimum)},
                      {"fills", std::move(fills)},
                      {"details", std::move(details)},
                      {"slice", f.slice_exact ? "computed" : "interpolated"},
                      {"image", f.image}});
  }
  return {{"format", "keylight-lightpath"},
          {"version", 1},
          {"scene", path.scene},
          {"scene_overrides", path.scene_overrides},
          {"fps", path.fps},
          {"continuity", path.continuity},
          {"bound_frame", path.bound_frame},
          {"max_speed_deg_s", path.max_speed_deg_s},
          {"max_accel_deg_s2", path.max_accel_deg_s2},
          {"bound_source", path.bound_source},
          {"slowest_feasible_speed_deg_s", path.slowest_feasible_speed_deg_s},
          {"search_mode", path.search_mode},
          {"slice_spacing_deg", path.slice_spacing_deg},
          {"grid", gridToJson(path.grid)},
          {"search_volume", path.search_volume},
          {"total_value", path.total_value},
          {"independent_total_value", path.independent_total_value},
          {"frames", std::move(frames)}};
}

LightPath lightPathFromJson(const nlohmann::json& j, const std::string& source) {
  LightPath path;
  try {
    if (j.at("format").get<std::string>() != "keylight-lightpath") fail(source, "not a keylight light path");
    path.scene = j.at("scene").get<std::string>();
    path.scene_overrides = j.value("scene_overrides", std::string());  // optional
    path.fps = j.at("fps").get<double>();
    if (!(path.fps > 0.0 && path.fps <= 1000.0)) fail(source, "\"fps\" must lie in (0, 1000]");
    path.continuity = j.at("continuity").get<std::string>();
    path.bound_frame = j.at("bound_frame").get<std::string>();
    path.max_speed_deg_s = j.at("max_speed_deg_s").get<double>();
    path.max_accel_deg_s2 = j.at("max_accel_deg_s2").get<double>();
    path.bound_source = j.at("bound_source").get<std::string>();
    path.slowest_feasible_speed_deg_s = j.at("slowest_feasible_speed_deg_s").get<double>();
    path.search_mode = j.at("search_mode").get<std::string>();
    path.slice_spacing_deg = j.value("slice_spacing_deg", 0.0);  // optional; absent means no spacing
    path.grid = gridFromJson(j.at("grid"), source);
    path.search_volume = j.at("search_volume").get<std::string>();
    path.total_value = j.at("total_value").get<double>();
    path.independent_total_value = j.at("independent_total_value").get<double>();
    for (const auto& fj : j.at("frames")) {
      LightPathFrame f;
      f.frame = intIn(fj, "frame", 0, kMaxPathFrames - 1, source);
      f.time_s = fj.at("time").get<double>();
      f.camera = cameraFromJson(fj.at("camera"), source);
      const auto& key = fj.at("key");
      f.key = lonLatFromJson(key);
      f.key_world = vec3FromJson(key.at("world"));
      f.key_value_smoothed = key.at("value").get<double>();
      f.key_node = intIn(key, "node", -1, path.grid.size() - 1, source);
      f.key_node_direction = lonLatFromJson(key.at("node_direction"));
      f.key_value = key.at("node_value").get<double>();
      const auto& opt = fj.at("optimum");
      f.optimum = lonLatFromJson(opt);
      f.optimum_world = vec3FromJson(opt.at("world"));
      f.optimum_value = opt.at("value").get<double>();
      f.optimum_node = intIn(opt, "node", -1, path.grid.size() - 1, source);
      for (const auto& p : fj.at("fills")) f.fills.push_back(plannedFromJson(p, source));
      for (const auto& p : fj.at("details")) f.details.push_back(plannedFromJson(p, source));
      f.image = fj.value("image", std::string());
      const std::string slice = fj.value("slice", std::string("computed"));
      if (slice != "computed" && slice != "interpolated") fail(source, "frame slice must be computed or interpolated");
      f.slice_exact = slice == "computed";
      path.frames.push_back(std::move(f));
    }
  } catch (const nlohmann::json::exception& e) {
    fail(source, std::string("bad light path: ") + jsonErrorText(e));
  } catch (const std::invalid_argument& e) {
    fail(source, e.what());
  }
  return path;
}

void writeLightPath(const fs::path& file, const LightPath& path) {
  writeTextFileAtomically(file, lightPathToJson(path).dump(1) + "\n");
}

LightPath readLightPath(const fs::path& file) {
  return lightPathFromJson(readJsonFile(file, "light path"), file.string());
}

}  // namespace keylight
