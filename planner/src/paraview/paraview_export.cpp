#include <keylight/planner/paraview_export.h>

#include <keylight/camera_paths/camera_path.h>
#include <keylight/planner/animation.h>
#include <keylight/render/image_io.h>
#include <keylight/render/transfer_function.h>

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <stdexcept>
#include <utility>
#include <vector>

namespace keylight {
namespace {

namespace fs = std::filesystem;

// The pvpython program. It reads everything planned from KEYLIGHT_DATA, the JSON block
// appended after it, so this text never changes with the light path.
constexpr std::string_view kScriptProgram =
    R"PY(# Keylight's planned lighting of an animation, for ParaView 5.11 (pvpython), written by
# `keylight export-paraview` (docs/file-formats.md, "ParaView export"). Run it as
#
#     xvfb-run -a pvpython THIS_SCRIPT [--output DIR]
#
# It opens the volume with the scene's transfer function and, for each frame of the light
# path, sets the frame's camera and Keylight's key, fill and detail lights as ParaView
# lights, and saves the frame as DIR/NNNN.png (NNNN: the light path's frame number).
#
# Everything planned is in the JSON block KEYLIGHT_DATA at the end of this file. A light
# there has the coordinates ParaView places it in ("Camera": x right, y up, z toward the
# eye, Keylight's eye frame; "Scene": world), the unit vector toward the light
# ("position"; the focal point is the origin, so the light is directional), and the
# intensity ParaView gives it.

import argparse
import json
import os
import sys
import time


def fail(message):
    sys.stderr.write('%s: error: %s\n' % (os.path.basename(sys.argv[0]) or 'lights.py', message))
    sys.exit(1)


def default_frames_dir(data):
    if data['frames_dir']:
        return data['frames_dir']
    script = globals().get('__file__')
    return os.path.join(os.path.dirname(os.path.abspath(script)) if script else os.getcwd(), 'paraview_frames')


def parse_arguments(data):
    parser = argparse.ArgumentParser(description="Renders Keylight's planned lighting in ParaView.")
    parser.add_argument('--output', metavar='DIR',
                        help='folder for the frames NNNN.png (default: %s)' % default_frames_dir(data))
    return parser.parse_args()


def open_volume(pvs, path):
    if not os.path.isfile(path):
        fail('%s: the volume does not exist' % path)
    reader = pvs.OpenDataFile(path)
    if reader is None:
        fail('%s: ParaView has no reader for this file' % path)
    reader.UpdatePipeline()
    arrays = reader.PointData.keys()
    if not arrays:
        fail('%s: no point data to render' % path)
    return reader, arrays[0]


def make_view(pvs, data):
    view = pvs.CreateView('RenderView')
    view.ViewSize = data['image_size']
    view.OrientationAxesVisibility = 0
    # ParaView's light kit off: only Keylight's lights shine.
    view.UseLight = 0
    if hasattr(view, 'UseColorPaletteForBackground'):
        view.UseColorPaletteForBackground = 0
    if hasattr(view, 'BackgroundColorMode'):
        view.BackgroundColorMode = 'Single Color'
    view.Background = data['background']
    view.CameraParallelProjection = 0
    return view


def show_volume(pvs, reader, array, view, data):
    display = pvs.Show(reader, view)
    display.SetRepresentationType('Volume')
    pvs.ColorBy(display, ('POINTS', array))
    tf = data['transfer_function']
    colors = pvs.GetColorTransferFunction(array)
    # The nodes are in data units, as in a ParaView preset: never rescaled to the data.
    colors.AutomaticRescaleRangeMode = 'Never'
    colors.ColorSpace = tf['ColorSpace']
    # Keylight interpolates HSV the short way round the hue circle.
    colors.HSVWrap = 1 if tf['ColorSpace'] == 'HSV' else 0
    colors.RGBPoints = tf['RGBPoints']
    colors.ScalarRangeInitialized = 1.0
    opacity = pvs.GetOpacityTransferFunction(array)
    opacity.Points = tf['Points']
    opacity.ScalarRangeInitialized = 1
    display.ScalarOpacityFunction = opacity
    display.ScalarOpacityUnitDistance = tf['ScalarOpacityUnitDistance']
    # Keylight's shading is diffuse only, plus the scene's ambient share.
    display.Shade = 1
    display.Diffuse = 1.0
    display.Specular = 0.0
    display.Ambient = data['ambient']
    return display


def light_one_side(view):
    # Keylight's diffuse ratio is max(0, n . l): a surface facing away from a light gets
    # none of it. VTK lights both sides (|n . l|), and ParaView switches that on again at
    # each render, so it is switched off as each render starts.
    view.GetRenderer().AddObserver('StartEvent', lambda renderer, event: renderer.SetTwoSidedLighting(0))


def add_ambient_light(pvs, view):
    # VTK's volume shading takes its ambient term from the lights' ambient colour, which
    # ParaView's lights leave black. This light adds no diffuse light, only a white ambient
    # colour, so that the representation's Ambient takes effect.
    light = pvs.AddLight(view=view)
    light.Type = 'Directional'
    light.Coords = 'Camera'
    light.Position = [0.0, 0.0, 1.0]
    light.FocalPoint = [0.0, 0.0, 0.0]
    light.DiffuseColor = [0.0, 0.0, 0.0]
    light.Intensity = 1.0
    light.GetClientSideObject().SetAmbientColor(1.0, 1.0, 1.0)


def add_lights(pvs, view, count):
    lights = []
    for _ in range(count):
        light = pvs.AddLight(view=view)
        light.Type = 'Directional'
        light.FocalPoint = [0.0, 0.0, 0.0]
        light.DiffuseColor = [1.0, 1.0, 1.0]
        lights.append(light)
    return lights


def set_frame(view, lights, frame):
    camera = frame['camera']
    view.CameraPosition = camera['Position']
    view.CameraFocalPoint = camera['FocalPoint']
    view.CameraViewUp = camera['ViewUp']
    view.CameraViewAngle = camera['ViewAngle']
    for k, light in enumerate(lights):
        if k < len(frame['lights']):
            planned = frame['lights'][k]
            light.Coords = planned['coords']
            light.Position = planned['position']
            light.Intensity = planned['intensity']
            light.Enable = 1
        else:
            light.Intensity = 0.0
            light.Enable = 0


def main():
    data = json.loads(KEYLIGHT_DATA)
    args = parse_arguments(data)
    frames_dir = os.path.abspath(args.output or default_frames_dir(data))
    # ParaView is imported after the arguments are read, so that --help needs none.
    import paraview.simple as pvs
    from paraview import servermanager

    reader, array = open_volume(pvs, data['volume'])
    view = make_view(pvs, data)
    show_volume(pvs, reader, array, view, data)
    # Only a built-in session (pvpython's default) renders in this process, where the
    # renderer and the lights' VTK objects can be reached.
    local = not servermanager.ActiveConnection.IsRemote()
    if local:
        light_one_side(view)
    else:
        print('note: connected to a server: surfaces facing away from a light are lit too')
    if data['ambient'] > 0.0:
        if local:
            add_ambient_light(pvs, view)
        else:
            print('note: connected to a server: the ambient share is left out')
    lights = add_lights(pvs, view, max(len(frame['lights']) for frame in data['frames']))
    crowded = [frame['frame'] for frame in data['frames'] if frame['dropped_lights']]
    if crowded:
        print('note: more lights than ParaView\'s volume mapper takes in frame(s) %s: the weakest are '
              'left out (dropped_lights in the data)' % ', '.join(str(f) for f in crowded))
    # paraview.simple resets the camera at a session's first render: that render happens
    # here, before any frame's camera is set.
    pvs.Render(view)

    os.makedirs(frames_dir, exist_ok=True)
    start = time.time()
    for frame in data['frames']:
        set_frame(view, lights, frame)
        name = os.path.join(frames_dir, '%04d.png' % frame['frame'])
        # Written under another name and renamed when complete, as Keylight writes files.
        partial = os.path.join(frames_dir, '%04d.partial.png' % frame['frame'])
        if not pvs.SaveScreenshot(partial, view, ImageResolution=data['image_size'], TransparentBackground=0):
            fail('%s: cannot write' % name)
        os.replace(partial, name)
    print('wrote %d frames (%d x %d) to %s in %.1f s' % (len(data['frames']), data['image_size'][0],
                                                         data['image_size'][1], frames_dir, time.time() - start))


)PY";

constexpr std::string_view kScriptEnd = R"PY(

if __name__ == '__main__':
    main()
)PY";

std::vector<double> vec(const glm::dvec3& v) { return {v.x, v.y, v.z}; }

constexpr double kDeg = 180.0 / std::numbers::pi;

// One light as ParaView gets it: its coordinates and its direction there.
nlohmann::json lightJson(const Light& light, const char* coords, const glm::dvec3& position) {
  return {{"role", lightRoleName(light.role)},
          {"coords", coords},
          {"position", vec(position)},
          {"longitude", light.direction.lon * kDeg},
          {"latitude", light.direction.lat * kDeg},
          {"planned_intensity", light.intensity}};
}

// A frame's camera and lights. The key light is fixed in the scene for a world-bound path
// and moves with the camera for an eye-bound one; fills and details are fitted to each
// frame in its eye frame, so they move with the camera. At most `slots` lights: the key
// and the strongest of the others. ParaView sums the lights' diffuse terms, so each gets
// its share of the planned intensities, which keeps the lit shade at most 1 - ambient as
// Keylight's normalisation does (docs/rendering.md, "Shading and light roles").
nlohmann::json frameJson(const LightPathFrame& frame, bool key_in_scene, std::size_t slots, double ambient) {
  const std::vector<Light> rig = frameRig(frame);  // key first, then fills, then details
  std::vector<std::size_t> order(rig.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin() + 1, order.end(),
                   [&](std::size_t a, std::size_t b) { return rig[a].intensity > rig[b].intensity; });
  std::vector<bool> kept(rig.size(), false);
  for (std::size_t k = 0; k < std::min(slots, order.size()); ++k) kept[order[k]] = true;
  double total = 0.0;
  for (std::size_t k = 0; k < rig.size(); ++k) total += kept[k] ? rig[k].intensity : 0.0;
  nlohmann::json lights = nlohmann::json::array(), dropped = nlohmann::json::array();
  for (std::size_t k = 0; k < rig.size(); ++k) {
    const Light& light = rig[k];
    const bool in_scene = k == 0 && key_in_scene;
    nlohmann::json j = in_scene ? lightJson(light, "Scene", frame.key_world)
                                : lightJson(light, "Camera", eyeVectorFromLonLat(light.direction));
    if (!kept[k]) {
      dropped.push_back(std::move(j));
      continue;
    }
    j["intensity"] = total > 0.0 ? (1.0 - ambient) * light.intensity / total : 0.0;
    lights.push_back(std::move(j));
  }
  return {{"frame", frame.frame},
          {"time", frame.time_s},
          {"camera", cameraToJson(frame.camera)},
          {"lights", std::move(lights)},
          {"dropped_lights", std::move(dropped)}};
}

// JSON text with no quote character and only ASCII, so that it sits in a Python raw
// string literal whatever paths it holds: ' (legal only inside JSON strings) becomes its
// escape \u0027.
std::string pythonSafeJson(const nlohmann::json& j) {
  std::string text;
  try {
    text = j.dump(-1, ' ', true);
  } catch (const nlohmann::json::type_error& e) {
    throw std::runtime_error(std::string("a path is not valid UTF-8: ") + e.what());
  }
  std::string out;
  out.reserve(text.size());
  for (char c : text) out += c == '\'' ? std::string("\\u0027") : std::string(1, c);
  return out;
}

// The data block: the scene's part one member a line, then one frame a line.
std::string dataBlock(const LightPath& path, const Scene& scene, const ParaViewExportOptions& options) {
  const bool key_in_scene = path.bound_frame == "world";
  const double ambient = scene.render.ambient;
  const std::size_t slots = static_cast<std::size_t>(options.max_lights - (ambient > 0.0 ? 1 : 0));
  // ParaView shows its background colour as given, where Keylight's is linear and its PNGs
  // sRGB-encoded: encode, so that ParaView's background looks as Keylight's frames do (a
  // state's background is decoded on the way in, docs/file-formats.md "ParaView state").
  // The transfer function's colours are reflectances and map 1:1.
  const glm::dvec3 linear_background = scene.render.background;
  const std::vector<double> background = {linearToSrgb(static_cast<float>(linear_background.x)),
                                          linearToSrgb(static_cast<float>(linear_background.y)),
                                          linearToSrgb(static_cast<float>(linear_background.z))};
  const fs::path volume = fs::absolute(scene.volume_path).lexically_normal();
  const std::vector<std::pair<std::string, nlohmann::json>> members = {
      {"format", "keylight-paraview-export"},
      {"version", 1},
      {"light_path", options.light_path_file},
      {"scene", scene.file.empty() ? std::string() : fs::absolute(scene.file).lexically_normal().string()},
      {"bound_frame", path.bound_frame},
      {"volume", volume.string()},
      {"image_size", {scene.render.width, scene.render.height}},
      {"background", background},
      {"ambient", ambient},
      {"transfer_function", transferFunctionToJson(scene.transfer_function)},
      {"frames_dir",
       options.frames_dir.empty() ? nlohmann::json(nullptr) : nlohmann::json(options.frames_dir.string())},
  };
  std::string text = "{\n";
  for (const auto& [name, value] : members) text += pythonSafeJson(name) + ": " + pythonSafeJson(value) + ",\n";
  text += "\"frames\": [\n";
  for (std::size_t k = 0; k < path.frames.size(); ++k)
    text += pythonSafeJson(frameJson(path.frames[k], key_in_scene, slots, ambient)) +
            (k + 1 < path.frames.size() ? ",\n" : "\n");
  return text + "]\n}";
}

void checkExportInputs(const LightPath& path, const Scene& scene, const ParaViewExportOptions& options) {
  if (path.frames.empty()) throw std::invalid_argument("paraViewScript: the light path has no frames");
  if (path.bound_frame != "world" && path.bound_frame != "eye")
    throw std::invalid_argument("paraViewScript: bound_frame must be \"world\" or \"eye\"");
  if (options.max_lights - (scene.render.ambient > 0.0 ? 1 : 0) < 1)
    throw std::invalid_argument("paraViewScript: max_lights leaves no room for the key light");
  for (const LightPathFrame& f : path.frames)
    if (!(glm::length(f.key_world) > 0.0) || !std::isfinite(glm::length(f.key_world)))
      throw std::invalid_argument("paraViewScript: frame " + std::to_string(f.frame) +
                                  ": the key light's world vector is not a direction");
}

}  // namespace

std::string paraViewScript(const LightPath& path, const Scene& scene, const ParaViewExportOptions& options) {
  checkExportInputs(path, scene, options);
  std::string script(kScriptProgram);
  script += "# The data block, JSON (docs/file-formats.md, \"ParaView export\").\n";
  script +=
      std::string(kParaViewDataBegin) + "\n" + dataBlock(path, scene, options) + "\n" + std::string(kParaViewDataEnd);
  return script + std::string(kScriptEnd);
}

}  // namespace keylight
