// `keylight export-paraview`: glue from a light path and its scene to the pvpython script
// of keylight/planner/paraview_export.h (docs/file-formats.md, "ParaView export").

#include <keylight/planner/light_path.h>
#include <keylight/planner/paraview_export.h>
#include <keylight/render/atomic_file.h>
#include <keylight/render/command_files.h>
#include <keylight/render/scene.h>

#include "commands.h"

#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

namespace keylight::cli {
namespace {

namespace fs = std::filesystem;

// A light path names its scene (and the scene laid over a ParaView state) as `animate` was
// given it, relative to the folder animate ran in: that is most often the current folder,
// and when the output folder has moved with its scene beside it, the light path's folder.
fs::path recordedFile(const std::string& name, const fs::path& light_path, const std::string& what) {
  const fs::path file(name);
  std::error_code ec;
  if (file.is_absolute() || fs::exists(file, ec)) return file;
  const fs::path beside = light_path.parent_path() / file;
  if (fs::exists(beside, ec)) return beside;
  throw std::runtime_error(light_path.string() + ": its " + what + " " + name +
                           " is neither in the current folder nor beside the light path (give --scene)");
}

void checkScriptPath(const fs::path& file) {
  std::string ext = file.extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".py") throw std::runtime_error(file.string() + ": unsupported output extension (use .py)");
  const fs::path folder = file.has_parent_path() ? file.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(folder, ec))
    throw std::runtime_error(file.string() + ": cannot write: folder " + folder.string() + " does not exist");
}

}  // namespace

int runExportParaView(const ExportParaViewOptions& opt) {
  const fs::path file = opt.lightpath, script = opt.output;
  checkScriptPath(script);
  const LightPath path = readLightPath(file);
  if (path.frames.empty()) throw std::runtime_error(file.string() + ": the light path has no frames");
  if (path.bound_frame != "world" && path.bound_frame != "eye")
    throw std::runtime_error(file.string() + ": bound_frame must be \"world\" or \"eye\"");

  // --scene replaces the light path's scene and the overrides recorded with it.
  fs::path scene_file, overrides;
  if (!opt.scene.empty()) {
    scene_file = opt.scene;
  } else {
    if (path.scene.empty()) throw std::runtime_error(file.string() + ": the light path names no scene (give --scene)");
    scene_file = recordedFile(path.scene, file, "scene");
    if (!path.scene_overrides.empty()) overrides = recordedFile(path.scene_overrides, file, "scene overrides");
  }
  const Scene scene = loadScene(scene_file, SceneLoadOptions{.overrides = overrides, .fps = path.fps});

  // The frames folder the script writes into by default; a relative one is taken from the
  // current folder now, so the script finds it from wherever it runs.
  const fs::path frames_dir = opt.frames_dir.empty() ? fs::path() : fs::absolute(opt.frames_dir).lexically_normal();
  CommandFiles files;
  files.addInput(file, "the light path");
  files.addScene(scene);
  files.addInput(overrides, "the scene overrides");
  files.addOutput(script, "-o");
  files.addOutputFolder(frames_dir.empty() ? fs::absolute(script).parent_path() / "paraview_frames" : frames_dir,
                        "the script's frames folder");
  files.check();

  ParaViewExportOptions options;
  options.frames_dir = frames_dir;
  options.light_path_file = fs::absolute(file).lexically_normal().string();
  std::string text;
  try {
    text = paraViewScript(path, scene, options);
  } catch (const std::exception& e) {
    throw std::runtime_error(file.string() + ": " + e.what());
  }
  writeFileAtomically(script, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    if (!out.flush()) throw std::runtime_error(script.string() + ": cannot write");
  });
  if (!opt.quiet)
    std::printf("wrote %s (%zu frames); run it as: xvfb-run -a pvpython %s [--output DIR]\n", script.c_str(),
                path.frames.size(), script.c_str());
  return 0;
}

}  // namespace keylight::cli
