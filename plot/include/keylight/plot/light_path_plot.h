#pragma once
// One figure of an animation's key-light path (docs/plotting.md), drawn with Cairo once
// and written as PNG and SVG (the same drawing on both surfaces):
//  1. the key light's longitude, latitude (eye frame, degrees) and angular speed per
//     frame: the planned path, the unconstrained per-frame optimum, the DP grid node;
//  2. sampled frames' objective slices of the search volume (longitude x latitude heat
//     maps, viridis, one colour scale), with the planned key light and the optimum;
//  3. the path on the unit sphere in the world frame (orthographic), with the optimum
//     and the camera's direction per frame.
// The title and a subtitle give the scene, continuity, bound, frames, fps, the largest
// step actually taken and the path's value against the independent per-frame optimum.

#include <keylight/planner/light_path.h>
#include <keylight/plot/chart.h>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

namespace keylight {

struct LightPathPlotOptions {
  int width = 1500;  // pixels of the PNG; the SVG has the same size in px
  int height = 1100;
  int slice_count = 6;  // sampled frames in panel 2 (1 to 12; fewer if the volume has fewer)
  // Panel 3's viewing direction (world, toward the viewer); zero = automatic: from the
  // mean key-light direction, or along the path's orbit axis when that mean is short.
  glm::dvec3 sphere_view{0.0, 0.0, 0.0};
  std::string title;  // replaces "Key-light path: SCENE" when not empty
};

// Draws the figure and writes it to png and svg; an empty path skips that output.
// volume may be null (panel 2 then says the search volume is not available); a volume
// whose size does not match its grid, or that holds none of the path's frames, is
// reported the same way. Each file is written atomically; both destination folders are
// checked before anything is written, and if the second file fails the first one just
// written is removed, so a failure leaves neither. Throws std::runtime_error
// "FILE: problem" on a write failure and std::invalid_argument for options out of range
// (width 400..16384, height 300..16384, slice_count 1..12, non-finite sphere_view).
void writeLightPathPlot(const LightPath& path, const SearchVolume* volume, const std::filesystem::path& png,
                        const std::filesystem::path& svg, const LightPathPlotOptions& options = {});

// The figure's geometry and helpers, exposed for tests.
namespace detail {

using PlotRect = chart::Rect;

struct LightPathPlotLayout {
  PlotRect title;                                                // title and subtitle band
  PlotRect key_per_frame, sampled_slices, sphere_path;           // eye-frame plots, objective slices, sphere
  PlotRect lon_plot, lat_plot, speed_plot;                       // panel 1's plotting areas
  std::vector<PlotRect> slice_plots;                             // panel 2, one per sampled frame (whole pixels)
  PlotRect colour_bar;                                           // panel 2
  double sphere_cx = 0.0, sphere_cy = 0.0, sphere_radius = 0.0;  // panel 3's disc
};
LightPathPlotLayout lightPathPlotLayout(const LightPathPlotOptions& options, int slice_count);

// Pixel of an eye-frame direction in a slice plot: longitude to the right, latitude
// upward; the plot spans the grid's nodes plus half a step on every side (each node's
// cell is centred on the node).
glm::dvec2 slicePixel(const PlotRect& plot, const SphericalGrid& grid, LonLat direction);

// Panel 3's orthographic view: world unit vectors toward the viewer, image right and
// image up, and the graticule's pole (the scene's mean camera view-up).
struct SphereView {
  glm::dvec3 toward_viewer{0.0, 0.0, 1.0};
  glm::dvec3 right{1.0, 0.0, 0.0};
  glm::dvec3 up{0.0, 1.0, 0.0};
  glm::dvec3 pole{0.0, 1.0, 0.0};
  bool automatic = true;
};
SphereView lightPathSphereView(const LightPath& path, const LightPathPlotOptions& options);

// Orthographic projection of a world direction (normalised first) onto the unit disc:
// x right, y up; front = on the hemisphere facing the viewer. The disc's pixel is
// (sphere_cx + sphere_radius * x, sphere_cy - sphere_radius * y).
struct SpherePoint {
  double x = 0.0, y = 0.0;
  bool front = true;
};
SpherePoint projectOnSphere(const SphereView& view, const glm::dvec3& direction);

// Indices into path.frames of the frames panel 2 shows: those with a slice in the
// volume, at most count, spread evenly, first and last included. Empty for a null or
// inconsistent volume.
std::vector<std::size_t> sampledSliceFrames(const LightPath& path, const SearchVolume* volume, int count);

// The planned key light's step between consecutive frames: the angle between the world
// vectors key_world (or between the eye vectors of key when eye_frame), in degrees, and
// that angle over the frames' time difference (frame numbers over fps; time_s when fps
// is not positive). frame_mid is halfway between the two frame numbers.
struct KeyStep {
  double frame_mid = 0.0;
  double step_deg = 0.0;
  double speed_deg_s = 0.0;
};
std::vector<KeyStep> keyLightSteps(const LightPath& path, bool eye_frame);

// Tick positions: multiples of a 1-2-2.5-5 step (angles: 5-10-15-30-45-90 degrees) in
// [lo, hi], about target of them.
std::vector<double> niceTicks(double lo, double hi, int target, bool angles = false);

}  // namespace detail
}  // namespace keylight
