#pragma once
// ParaView state files written in code, in the XML layout ParaView 5.11 saves (the same
// proxies, properties and enumeration domains), so that tests can vary one thing at a
// time. scripts/paraview-tests.sh checks the reader against states ParaView itself saves.

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

namespace keylight::test {

struct StateKeyframe {
  double key_time = 0.0;
  glm::dvec3 position{0.0, -100.0, 0.0};
  glm::dvec3 focal_point{0.0};
  glm::dvec3 view_up{0.0, 0.0, 1.0};
  double view_angle = 30.0;
};

struct StateSpec {
  std::vector<StateKeyframe> keyframes;  // empty: no camera cue
  int mode = 0;                          // 0 Interpolate Camera, 1 Path-based, 2 Follow-data
  int interpolation = 1;                 // 0 Linear, 1 Spline
  int play_mode = 0;                     // 0 Sequence, 1 Real Time, 2 Snap To TimeSteps
  int number_of_frames = 5;
  double duration_s = 4.0;
  double scene_start = 0.0, scene_end = 1.0;
  int cue_time_mode = 0;  // 0 Normalized, 1 Relative
  double cue_start = 0.0, cue_end = 1.0;
  bool parallel_projection = false;
  std::string volume_file;  // empty: no volume representation
  std::string reader_type = "NrrdReader";
  bool reader_has_file = true;
  std::vector<double> rgb_points{0.0, 0.0, 0.0, 0.0, 255.0, 1.0, 0.9, 0.8};
  int color_space = 2;  // Lab
  std::vector<double> opacity_points{0.0, 0.0, 0.5, 0.0, 255.0, 0.8, 0.5, 0.0};
  double unit_distance = 2.5;
  double ambient = 0.1;
  int view_width = 96, view_height = 64;
  glm::dvec3 background{0.1, 0.2, 0.3};
};

inline std::string stateXml(const StateSpec& s) {
  std::ostringstream x;
  x.precision(17);
  const auto element = [&](const char* name, const std::vector<double>& values) {
    x << "      <Property name=\"" << name << "\" id=\"p." << name << "\" number_of_elements=\"" << values.size()
      << "\">\n";
    for (std::size_t i = 0; i < values.size(); ++i)
      x << "        <Element index=\"" << i << "\" value=\"" << values[i] << "\"/>\n";
    x << "      </Property>\n";
  };
  const auto text = [&](const char* name, const std::string& value) {
    x << "      <Property name=\"" << name << "\" id=\"p." << name << "\" number_of_elements=\"1\">\n"
      << "        <Element index=\"0\" value=\"" << value << "\"/>\n      </Property>\n";
  };
  const auto enumerated = [&](const char* name, int value, const std::vector<std::string>& entries) {
    x << "      <Property name=\"" << name << "\" id=\"p." << name << "\" number_of_elements=\"1\">\n"
      << "        <Element index=\"0\" value=\"" << value << "\"/>\n        <Domain name=\"enum\" id=\"d\">\n";
    for (std::size_t i = 0; i < entries.size(); ++i)
      x << "          <Entry value=\"" << i << "\" text=\"" << entries[i] << "\"/>\n";
    x << "        </Domain>\n      </Property>\n";
  };
  const auto refs = [&](const char* name, const std::vector<int>& ids) {
    x << "      <Property name=\"" << name << "\" id=\"p." << name << "\" number_of_elements=\"" << ids.size()
      << "\">\n";
    for (int id : ids) x << "        <Proxy value=\"" << id << "\"/>\n";
    x << "      </Property>\n";
  };
  const auto vec = [](const glm::dvec3& v) { return std::vector<double>{v.x, v.y, v.z}; };

  x << "<GenericParaViewApplication>\n  <ServerManagerState version=\"5.11.0\">\n";
  x << "    <Proxy group=\"animation\" type=\"AnimationScene\" id=\"1\" servers=\"16\">\n";
  refs("Cues", s.keyframes.empty() ? std::vector<int>{} : std::vector<int>{2});
  element("Duration", {s.duration_s});
  element("StartTime", {s.scene_start});
  element("EndTime", {s.scene_end});
  element("NumberOfFrames", {static_cast<double>(s.number_of_frames)});
  enumerated("PlayMode", s.play_mode, {"Sequence", "Real Time", "Snap To TimeSteps"});
  x << "    </Proxy>\n";
  if (!s.keyframes.empty()) {
    x << "    <Proxy group=\"animation\" type=\"CameraAnimationCue\" id=\"2\" servers=\"16\">\n";
    refs("AnimatedProxy", {10});
    element("Enabled", {1.0});
    element("StartTime", {s.cue_start});
    element("EndTime", {s.cue_end});
    enumerated("TimeMode", s.cue_time_mode, {"Normalized", "Relative"});
    enumerated("Interpolation", s.interpolation, {"Linear", "Spline"});
    enumerated("Mode", s.mode, {"Interpolate Camera", "Path-based", "Follow-data"});
    std::vector<int> ids;
    for (std::size_t k = 0; k < s.keyframes.size(); ++k) ids.push_back(100 + static_cast<int>(k));
    refs("KeyFrames", ids);
    x << "    </Proxy>\n";
    for (std::size_t k = 0; k < s.keyframes.size(); ++k) {
      const StateKeyframe& kf = s.keyframes[k];
      x << "    <Proxy group=\"animation_keyframes\" type=\"CameraKeyFrame\" id=\"" << 100 + k
        << "\" servers=\"16\">\n";
      element("KeyTime", {kf.key_time});
      element("Position", vec(kf.position));
      element("FocalPoint", vec(kf.focal_point));
      element("ViewUp", vec(kf.view_up));
      element("ViewAngle", {kf.view_angle});
      element("ParallelScale", {1.0});
      x << "    </Proxy>\n";
    }
  }
  x << "    <Proxy group=\"views\" type=\"RenderView\" id=\"10\" servers=\"21\">\n";
  element("CameraPosition", {0.0, -500.0, 0.0});
  element("CameraFocalPoint", {0.0, 0.0, 0.0});
  element("CameraViewUp", {0.0, 0.0, 1.0});
  element("CameraViewAngle", {30.0});
  element("CameraParallelProjection", {s.parallel_projection ? 1.0 : 0.0});
  element("ViewSize", {static_cast<double>(s.view_width), static_cast<double>(s.view_height)});
  element("Background", vec(s.background));
  element("UseColorPaletteForBackground", {0.0});
  refs("Representations", s.volume_file.empty() ? std::vector<int>{} : std::vector<int>{20});
  x << "    </Proxy>\n";
  if (!s.volume_file.empty()) {
    x << "    <Proxy group=\"representations\" type=\"UniformGridRepresentation\" id=\"20\" servers=\"21\">\n";
    refs("Input", {30});
    text("Representation", "Volume");
    element("Visibility", {1.0});
    refs("LookupTable", {40});
    refs("ScalarOpacityFunction", {41});
    element("ScalarOpacityUnitDistance", {s.unit_distance});
    element("Ambient", {s.ambient});
    x << "    </Proxy>\n";
    x << "    <Proxy group=\"sources\" type=\"" << s.reader_type << "\" id=\"30\" servers=\"1\">\n";
    if (s.reader_has_file) text("FileName", s.volume_file);
    x << "    </Proxy>\n";
    x << "    <Proxy group=\"lookup_tables\" type=\"PVLookupTable\" id=\"40\" servers=\"21\">\n";
    element("RGBPoints", s.rgb_points);
    enumerated("ColorSpace", s.color_space, {"RGB", "HSV", "Lab", "Diverging", "Lab/CIEDE2000", "Step"});
    x << "    </Proxy>\n";
    x << "    <Proxy group=\"piecewise_functions\" type=\"PiecewiseFunction\" id=\"41\" servers=\"21\">\n";
    element("Points", s.opacity_points);
    x << "    </Proxy>\n";
  }
  x << "    <ProxyCollection name=\"sources\">\n      <Item id=\"30\" name=\"engine.nrrd\"/>\n"
    << "    </ProxyCollection>\n    <ProxyCollection name=\"animation\">\n"
    << "      <Item id=\"2\" name=\"CameraAnimationCue1\"/>\n    </ProxyCollection>\n";
  x << "  </ServerManagerState>\n</GenericParaViewApplication>\n";
  return x.str();
}

inline void writeState(const std::filesystem::path& file, const StateSpec& spec) {
  std::ofstream(file) << stateXml(spec);
}

}  // namespace keylight::test
