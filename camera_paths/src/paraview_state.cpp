#include <keylight/camera_paths/paraview_state.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <stdexcept>
#include <string>
#include <system_error>

#include <pugixml.hpp>

#include "validation.h"

namespace keylight {
namespace {

namespace fs = std::filesystem;
using detail::formatNumber;

// The largest view side a state may give, in pixels (a render view is a window).
constexpr int kMaxViewSize = 1 << 16;

[[noreturn]] void fail(const fs::path& file, const std::string& problem) {
  throw std::runtime_error(file.string() + ": " + problem);
}

// A state is a flat list of proxies, each <Proxy group type id> holding
// <Property name> elements whose values are <Element index value> (numbers, strings) or
// <Proxy value> (references to other proxies by id).
class StateXml {
 public:
  explicit StateXml(const fs::path& file) : file_(file) {
    const pugi::xml_parse_result parsed = document_.load_file(file.c_str());
    if (!parsed) {
      std::error_code ec;
      if (!fs::is_regular_file(file, ec)) fail(file, "cannot open");
      fail(file, std::string("invalid XML at byte ") + std::to_string(parsed.offset) + ": " + parsed.description());
    }
    const pugi::xml_node state = document_.document_element().child("ServerManagerState");
    if (!state) fail(file, "not a ParaView state (no ServerManagerState element)");
    for (pugi::xml_node proxy : state.children("Proxy")) by_id_[proxy.attribute("id").as_string()] = proxy;
    for (pugi::xml_node collection : state.children("ProxyCollection")) {
      for (pugi::xml_node item : collection.children("Item")) {
        names_[item.attribute("id").as_string()] = item.attribute("name").as_string();
      }
    }
    state_ = state;
  }

  const fs::path& file() const { return file_; }

  std::vector<pugi::xml_node> proxies(const char* group, const char* type) const {
    std::vector<pugi::xml_node> out;
    for (pugi::xml_node proxy : state_.children("Proxy")) {
      if (std::string_view(proxy.attribute("group").as_string()) == group &&
          std::string_view(proxy.attribute("type").as_string()) == type)
        out.push_back(proxy);
    }
    return out;
  }

  pugi::xml_node proxy(const std::string& id) const {
    const auto it = by_id_.find(id);
    return it == by_id_.end() ? pugi::xml_node() : it->second;
  }

  // The proxy's name in the pipeline browser, else its type and id.
  std::string name(pugi::xml_node proxy) const {
    const auto it = names_.find(proxy.attribute("id").as_string());
    if (it != names_.end() && !it->second.empty()) return it->second;
    return std::string(proxy.attribute("type").as_string()) + " " + proxy.attribute("id").as_string();
  }

  static pugi::xml_node property(pugi::xml_node proxy, const char* name) {
    return proxy.find_child_by_attribute("Property", "name", name);
  }

  std::vector<std::string> strings(pugi::xml_node proxy, const char* name) const {
    std::vector<std::string> out;
    for (pugi::xml_node e : property(proxy, name).children("Element")) out.push_back(e.attribute("value").as_string());
    return out;
  }

  std::vector<double> numbers(pugi::xml_node proxy, const char* name) const {
    std::vector<double> out;
    for (const std::string& text : strings(proxy, name)) {
      std::size_t used = 0;
      double value = 0.0;
      try {
        value = std::stod(text, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != text.size() || !std::isfinite(value)) {
        fail(file_, this->name(proxy) + "." + name + ": expected numbers, got \"" + text + "\"");
      }
      out.push_back(value);
    }
    return out;
  }

  // Exactly `count` numbers, or `fallback` when the property is absent.
  std::vector<double> numbers(pugi::xml_node proxy, const char* name, std::size_t count,
                              std::optional<std::vector<double>> fallback = std::nullopt) const {
    if (!property(proxy, name) || strings(proxy, name).empty()) {
      if (fallback) return *fallback;
      fail(file_, name + std::string(" of ") + this->name(proxy) + " is missing");
    }
    std::vector<double> values = numbers(proxy, name);
    if (values.size() != count) {
      fail(file_, this->name(proxy) + "." + name + ": expected " + std::to_string(count) + " numbers, got " +
                      std::to_string(values.size()));
    }
    return values;
  }

  double number(pugi::xml_node proxy, const char* name, double fallback) const {
    return numbers(proxy, name, 1, std::vector<double>{fallback})[0];
  }

  // `value` of proxy.name as a whole number in [lo, hi] (an enumeration's index, a size):
  // anything else is an error, not a conversion that overflows.
  int wholeNumber(pugi::xml_node proxy, const char* name, double value, int lo, int hi) const {
    if (!(value >= lo && value <= hi) || value != std::floor(value)) {
      fail(file_, this->name(proxy) + "." + name + ": expected a whole number from " + std::to_string(lo) + " to " +
                      std::to_string(hi) + ", got " + formatNumber(value));
    }
    return static_cast<int>(value);
  }
  // An enumeration's index, or `fallback` when the property is absent.
  int enumIndex(pugi::xml_node proxy, const char* name, int fallback) const {
    return wholeNumber(proxy, name, number(proxy, name, fallback), 0, kMaxEnumIndex);
  }
  static constexpr int kMaxEnumIndex = 1 << 16;

  glm::dvec3 vec3(pugi::xml_node proxy, const char* name) const {
    const std::vector<double> v = numbers(proxy, name, 3);
    return {v[0], v[1], v[2]};
  }

  std::vector<pugi::xml_node> referenced(pugi::xml_node proxy, const char* name) const {
    std::vector<pugi::xml_node> out;
    for (pugi::xml_node ref : property(proxy, name).children("Proxy")) {
      pugi::xml_node target = this->proxy(ref.attribute("value").as_string());
      if (!target) {
        fail(file_, this->name(proxy) + "." + name + " refers to proxy " + ref.attribute("value").as_string() +
                        ", which the state does not hold");
      }
      out.push_back(target);
    }
    return out;
  }

  // The text ParaView shows for an enumerated property's value (its domain's entry).
  std::string enumText(pugi::xml_node proxy, const char* name, int value) const {
    for (pugi::xml_node entry : property(proxy, name).child("Domain").children("Entry")) {
      if (entry.attribute("value").as_int() == value) return entry.attribute("text").as_string();
    }
    return std::to_string(value);
  }

 private:
  fs::path file_;
  pugi::xml_document document_;
  pugi::xml_node state_;
  std::map<std::string, pugi::xml_node> by_id_;
  std::map<std::string, std::string> names_;
};

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

Camera viewCamera(const StateXml& xml, pugi::xml_node view) {
  Camera c;
  c.position = xml.vec3(view, "CameraPosition");
  c.focal_point = xml.vec3(view, "CameraFocalPoint");
  c.view_up = xml.vec3(view, "CameraViewUp");
  c.view_angle_deg = xml.number(view, "CameraViewAngle", 30.0);
  return c;
}

// The keyframes of an "Interpolate Camera" cue, as fractions of the whole animation.
ParaViewCameraAnimation readCameraCue(const StateXml& xml, pugi::xml_node scene, pugi::xml_node cue) {
  const std::string cue_name = xml.name(cue);
  const int mode = xml.enumIndex(cue, "Mode", 0);
  if (mode != 0) {
    fail(xml.file(), cue_name + " is in ParaView's \"" + xml.enumText(cue, "Mode", mode) +
                         "\" mode; Keylight reads camera cues in \"Interpolate Camera\" mode (set the camera "
                         "track's mode in ParaView's Animation View, or give the path with --path)");
  }
  ParaViewCameraAnimation animation;
  const int interpolation = xml.enumIndex(cue, "Interpolation", 1);
  if (interpolation != 0 && interpolation != 1) {
    fail(xml.file(), cue_name + ".Interpolation: unknown value " + std::to_string(interpolation));
  }
  animation.interpolation = interpolation == 0 ? KeyframeInterpolation::Linear : KeyframeInterpolation::Spline;

  // The cue spans [cue_start, cue_end] of the scene: fractions of it in Normalized time
  // mode, scene times in Relative mode (ParaView's vtkAnimationCue time modes).
  const double scene_start = xml.number(scene, "StartTime", 0.0), scene_end = xml.number(scene, "EndTime", 1.0);
  double cue_start = xml.number(cue, "StartTime", 0.0), cue_end = xml.number(cue, "EndTime", 1.0);
  if (xml.number(cue, "TimeMode", 0.0) != 0.0) {
    if (!(scene_end > scene_start)) fail(xml.file(), "the animation scene's EndTime is not after its StartTime");
    cue_start = (cue_start - scene_start) / (scene_end - scene_start);
    cue_end = (cue_end - scene_start) / (scene_end - scene_start);
  }
  if (!(cue_start >= 0.0 && cue_end <= 1.0 && cue_end > cue_start)) {
    fail(xml.file(), cue_name + " spans " + formatNumber(cue_start) + " to " + formatNumber(cue_end) +
                         " of the animation; expected an interval within [0, 1]");
  }

  for (pugi::xml_node key : xml.referenced(cue, "KeyFrames")) {
    const std::string key_name = cue_name + " keyframe " + std::to_string(animation.keyframes.size());
    const double key_time = xml.number(key, "KeyTime", 0.0);
    if (!(key_time >= 0.0 && key_time <= 1.0)) {
      fail(xml.file(), key_name + ": KeyTime " + formatNumber(key_time) + " lies outside ParaView's [0, 1]");
    }
    CameraKeyframe keyframe;
    keyframe.time = cue_start + key_time * (cue_end - cue_start);
    keyframe.camera.position = xml.vec3(key, "Position");
    keyframe.camera.focal_point = xml.vec3(key, "FocalPoint");
    keyframe.camera.view_up = xml.vec3(key, "ViewUp");
    keyframe.camera.view_angle_deg = xml.number(key, "ViewAngle", 30.0);
    try {
      normalizedCamera(keyframe.camera);
    } catch (const std::invalid_argument& e) {
      fail(xml.file(), key_name + ": " + e.what());
    }
    animation.keyframes.push_back(keyframe);
  }
  if (animation.keyframes.size() < 2) {
    // ParaView itself refuses to animate such a cue ("Too few keyframes to animate").
    fail(xml.file(), cue_name + " has " + std::to_string(animation.keyframes.size()) +
                         " keyframe(s); a camera animation needs at least two");
  }
  std::stable_sort(animation.keyframes.begin(), animation.keyframes.end(),
                   [](const CameraKeyframe& a, const CameraKeyframe& b) { return a.time < b.time; });
  for (std::size_t k = 1; k < animation.keyframes.size(); ++k) {
    if (animation.keyframes[k].time == animation.keyframes[k - 1].time) {
      fail(xml.file(), cue_name + ": two keyframes share the key time " + formatNumber(animation.keyframes[k].time));
    }
  }

  const int play_mode = xml.enumIndex(scene, "PlayMode", 0);
  if (play_mode == 0) {
    animation.play_mode = ParaViewCameraAnimation::PlayMode::Sequence;
    const double frames = xml.number(scene, "NumberOfFrames", 10.0);
    if (!(frames >= 2.0 && frames < static_cast<double>(kMaxPathFrames)) || frames != std::floor(frames)) {
      fail(xml.file(), "the animation scene's NumberOfFrames " + formatNumber(frames) +
                           " must be a whole number from 2 to " + std::to_string(kMaxPathFrames - 1));
    }
    animation.number_of_frames = static_cast<int>(frames);
  } else if (play_mode == 1) {
    animation.play_mode = ParaViewCameraAnimation::PlayMode::RealTime;
    animation.duration_s = xml.number(scene, "Duration", 10.0);
    if (!(animation.duration_s > 0.0)) {
      fail(xml.file(), "the animation scene's Duration " + formatNumber(animation.duration_s) + " s must be positive");
    }
  } else {
    fail(xml.file(), "the animation scene plays in \"" + xml.enumText(scene, "PlayMode", play_mode) +
                         "\" mode, which follows the data's time steps; Keylight animates a static volume: set "
                         "the scene's mode to Sequence or Real Time");
  }
  return animation;
}

// The reader's file: where the state says, or, when that path does not exist (a state
// moved with its data), the same file name beside the state.
fs::path findVolumeFile(const StateXml& xml, pugi::xml_node reader, const std::string& reader_name) {
  std::vector<std::string> names = xml.strings(reader, "FileName");
  if (names.empty()) names = xml.strings(reader, "FileNames");
  if (names.empty()) {
    fail(xml.file(), "the volume is drawn from " + reader_name + " (" + reader.attribute("type").as_string() +
                         "), which is not a file reader; Keylight reads the volume file itself: give it with "
                         "--scene (a scene JSON with \"volume\")");
  }
  if (names.size() > 1) {
    fail(xml.file(), reader_name + " reads a series of " + std::to_string(names.size()) +
                         " files; Keylight animates one static volume");
  }
  const fs::path stored = names.front();
  const std::string extension = lower(stored.extension().string());
  if (extension != ".nrrd" && extension != ".nhdr" && extension != ".mhd" && extension != ".mha") {
    fail(xml.file(), "the volume " + stored.string() + " (" + reader.attribute("type").as_string() +
                         ") is in a format Keylight does not read; it reads NRRD (.nrrd, .nhdr) and MetaImage "
                         "(.mhd, .mha)");
  }
  std::error_code ec;
  const fs::path state_dir = xml.file().has_parent_path() ? xml.file().parent_path() : fs::path(".");
  const fs::path beside = state_dir / stored.filename();
  if (fs::is_regular_file(stored, ec)) return stored;
  if (stored.is_relative() && fs::is_regular_file(state_dir / stored, ec)) return state_dir / stored;
  if (fs::is_regular_file(beside, ec)) return beside;
  fail(xml.file(), "the volume " + stored.string() + " is not there, nor is " + beside.string() +
                       " (give the volume with --scene)");
}

// The first visible volume representation of the view, its reader and transfer function.
std::optional<ParaViewVolume> readVolume(const StateXml& xml, pugi::xml_node view) {
  for (pugi::xml_node representation : xml.referenced(view, "Representations")) {
    const std::vector<std::string> kind = xml.strings(representation, "Representation");
    if (kind.empty() || kind.front() != "Volume" || xml.number(representation, "Visibility", 1.0) == 0.0) continue;
    const std::vector<pugi::xml_node> inputs = xml.referenced(representation, "Input");
    if (inputs.empty()) fail(xml.file(), xml.name(representation) + " has no input");
    ParaViewVolume volume;
    pugi::xml_node reader = inputs.front();
    volume.name = xml.name(reader);
    volume.reader = reader.attribute("type").as_string();
    volume.file = findVolumeFile(xml, reader, volume.name);

    const std::vector<pugi::xml_node> lut = xml.referenced(representation, "LookupTable");
    const std::vector<pugi::xml_node> opacity = xml.referenced(representation, "ScalarOpacityFunction");
    if (lut.empty() || opacity.empty()) {
      fail(xml.file(), xml.name(representation) + " has no colour or opacity transfer function");
    }
    volume.rgb_points = xml.numbers(lut.front(), "RGBPoints");
    const int color_space = xml.enumIndex(lut.front(), "ColorSpace", 0);
    volume.color_space = xml.enumText(lut.front(), "ColorSpace", color_space);
    volume.opacity_points = xml.numbers(opacity.front(), "Points");
    volume.scalar_opacity_unit_distance = xml.number(representation, "ScalarOpacityUnitDistance", 1.0);
    volume.ambient = xml.number(representation, "Ambient", 0.0);
    return volume;
  }
  return std::nullopt;
}

}  // namespace

bool isParaViewState(const fs::path& file) { return lower(file.extension().string()) == ".pvsm"; }

double ParaViewCameraAnimation::durationAt(double fps) const {
  return play_mode == PlayMode::Sequence ? (number_of_frames - 1) / fps : duration_s;
}

CameraPath ParaViewCameraAnimation::pathAt(double fps) const {
  const double duration = durationAt(fps);
  std::vector<CameraKeyframe> keys = keyframes;
  for (CameraKeyframe& k : keys) k.time *= duration;
  return CameraPath::fromKeyframes(std::move(keys), interpolation, duration);
}

ParaViewState readParaViewState(const fs::path& file) {
  const StateXml xml(file);
  ParaViewState state;
  state.file = file;

  const std::vector<pugi::xml_node> views = xml.proxies("views", "RenderView");
  if (views.empty()) fail(file, "the state has no render view");
  // The view the camera cue animates, else the first render view.
  pugi::xml_node view = views.front();
  pugi::xml_node scene;
  pugi::xml_node cue;
  const std::vector<pugi::xml_node> scenes = xml.proxies("animation", "AnimationScene");
  if (!scenes.empty()) {
    scene = scenes.front();
    for (pugi::xml_node c : xml.referenced(scene, "Cues")) {
      if (std::string_view(c.attribute("type").as_string()) != "CameraAnimationCue") continue;
      if (xml.number(c, "Enabled", 1.0) == 0.0 || xml.referenced(c, "KeyFrames").empty()) continue;
      cue = c;
      const std::vector<pugi::xml_node> animated = xml.referenced(c, "AnimatedProxy");
      if (!animated.empty()) view = animated.front();
      break;
    }
  }
  if (xml.number(view, "CameraParallelProjection", 0.0) != 0.0) {
    fail(file, xml.name(view) + " uses a parallel projection; Keylight renders perspective views only");
  }
  state.view_camera = viewCamera(xml, view);
  const std::vector<double> size = xml.numbers(view, "ViewSize", 2, std::vector<double>{0.0, 0.0});
  state.view_width = xml.wholeNumber(view, "ViewSize", size[0], 0, kMaxViewSize);
  state.view_height = xml.wholeNumber(view, "ViewSize", size[1], 0, kMaxViewSize);
  // The background: the view's own, which ParaView keeps equal to the palette's when
  // UseColorPaletteForBackground is on (the palette proxy's is used when present).
  std::vector<double> background = xml.numbers(view, "Background", 3, std::vector<double>{0.0, 0.0, 0.0});
  if (xml.number(view, "UseColorPaletteForBackground", 0.0) != 0.0) {
    for (pugi::xml_node palette : xml.proxies("settings", "ColorPalette")) {
      background = xml.numbers(palette, "Background", 3, background);
    }
  }
  state.background = {background[0], background[1], background[2]};
  if (cue) {
    try {
      state.animation = readCameraCue(xml, scene, cue);
    } catch (const std::runtime_error& e) {
      state.animation_problem = e.what();
    }
  }
  state.volume = readVolume(xml, view);
  return state;
}

}  // namespace keylight
