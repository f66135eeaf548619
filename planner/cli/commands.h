#pragma once
// The subcommands main.cpp dispatches to that live in their own files.

#include <keylight/planner/global_effects.h>
#include <keylight/planner/spherical_grid.h>

#include <optional>
#include <string>

namespace keylight::cli {

struct AnimateOptions {
  std::string scene, path, output;
  double fps = 30.0;
  std::string continuity = "c1";
  std::string bound_frame = "world";
  std::optional<double> max_speed, max_accel;
  std::string frames;  // "A", "A-B", "A-"
  bool relax = false;
  bool accurate = false, literal = false;
  int key_n = kDefaultKeyGridN, accessory_n = kDefaultAccessoryGridN, view_size = 128;
  int phases = 1;  // AnimationSettings::phases
  std::string basis = basisLayoutName(kDefaultBasisLayout);
  double basis_aperture_deg = kDefaultBasisAperture * 180.0 / 3.14159265358979323846;  // docs/speed-accuracy.md
  double slice_spacing_deg = 0.0;
  bool no_accessories = false, no_render = false, no_video = false, exr = false;
  bool quiet = false;
};
int runAnimate(const AnimateOptions& options);

struct PlotOptions {
  std::string lightpath;
  std::string output;  // prefix; default: beside the light path, same stem
  bool quiet = false;
};
int runPlot(const PlotOptions& options);

}  // namespace keylight::cli
