#pragma once
// The subcommands main.cpp dispatches to that live in their own files.

#include <keylight/planner/view_plan.h>
#include <keylight/planner/work_group.h>

#include <CLI/CLI.hpp>

#include <optional>
#include <string>

namespace keylight::cli {

// The view planner's flags, shared by `plan` and `animate` (each frame of an animation is
// planned as `plan` plans its camera). Defaults are the library's (PlanSettings::defaults());
// angles are in degrees here and radians in PlanSettings.
struct PlanFlags {
  PlanSettings settings = PlanSettings::defaults();
  bool accurate = false;
  std::string basis = basisLayoutName(PlanSettings::defaults().basis_layout);
  double basis_aperture_deg = PlanSettings::defaults().basis_aperture * 180.0 / 3.14159265358979323846;
  double check_separation_deg = -1.0;  // < 0: the library's default
  std::string device = "auto";         // the slice engine's backend (parseSliceDevice)

  // The settings with the flags applied; the slice engine is made here (an OpenCL
  // device's program is built once per process), so this throws std::runtime_error with
  // one line when --device names a device that cannot be used.
  PlanSettings toSettings() const;
};
// Registers the planner's flags on a subcommand.
void addPlanFlags(CLI::App& command, PlanFlags& flags);
// validatePlanSettings, its errors naming the flags instead of the settings.
void validatePlanFlags(const PlanSettings& settings);

// A number option's check: finite (no nan, no inf) and in [min, max] (or (0, max] with
// positive_only). CLI11's Range lets NaN through, as every comparison with it is false.
CLI::Validator finiteRange(double min, double max);
CLI::Validator finitePositive(double max = 1e12);

struct AnimateOptions {
  std::string scene, path, output;
  std::string scene_overrides;  // --scene: a scene JSON laid over a ParaView state
  double fps = 30.0;
  std::string continuity = "c1";
  std::string bound_frame = "world";
  std::optional<double> max_speed, max_accel;
  std::string frames;  // --frame: the job's frames, "A", "A-B", "A-"
  // --stage: "all" (default), or one batch stage: "slices", "path" or "frames"
  // (docs/animation.md, "Distributed runs"); --frames: that stage's share of the frames.
  std::string stage = "all";
  std::string stage_frames;
  bool relax = false;
  PlanFlags plan;
  double slice_spacing_deg = 0.0;
  bool no_accessories = false, no_render = false, no_video = false, exr = false;
  bool quiet = false;
};
// Runs the job, or the stage it names, as this process's part of group.
int runAnimate(const AnimateOptions& options, WorkGroup& group);

struct PlotOptions {
  std::string lightpath;
  std::string output;  // prefix; default: beside the light path, same stem
  bool quiet = false;
};
int runPlot(const PlotOptions& options);

// `keylight export-paraview`: a light path as a pvpython script (export_paraview.cpp).
struct ExportParaViewOptions {
  std::string lightpath;
  std::string output;      // the script (.py)
  std::string scene;       // the scene to load instead of the one the light path names
  std::string frames_dir;  // the script's default frames folder ("": paraview_frames/ beside it)
  bool quiet = false;
};
int runExportParaView(const ExportParaViewOptions& options);

}  // namespace keylight::cli
