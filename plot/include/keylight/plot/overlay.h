#pragma once
// The render overlay (`keylight render --overlay`): a light-direction gizmo drawn over
// the finished 8-bit image, in the manner of the paper's Fig. 1 (docs/rendering.md
// "Overlay"). Drawn with Cairo (anti-aliased strokes and text).

#include <keylight/render/lights.h>

#include <cstdint>
#include <vector>

namespace keylight {

struct OverlayOptions {
  bool show_key_grid = false;        // key-light search space: lon [0, pi], lat [0, pi/3], black
  bool show_accessory_grid = false;  // accessory search space: lon [-pi, pi), lat [0, pi/2], blue
  // Size of the gizmo relative to the default (radius 15 % of the image's smaller side);
  // line widths, dots and text follow. Must be finite and > 0.
  double scale = 1.0;
};

// Where drawLightOverlay puts the gizmo, in pixels (x right, y down from the top-left
// corner): the centre (the view axis) and the rim's radius (directions perpendicular to
// the view axis).
struct GizmoLayout {
  double cx = 0.0, cy = 0.0, radius = 0.0;
};
GizmoLayout lightGizmoLayout(int width, int height, const OverlayOptions& options);

// Draws the gizmo in place into the bottom-left corner of an 8-bit sRGB RGB image
// (width * height * 3 bytes, row 0 at the top). `lights` are in the eye frame
// (lights.h). The circle is the view hemisphere seen from the viewer (orthographic);
// each light is an arrow from the centre (the view axis) to its direction's projection,
// ending in a disc whose area is proportional to intensity / max intensity, with the
// intensity printed beside it. Colours by role: key red, fill green, detail light blue.
// Lights behind the object (z < 0) have a dashed shaft and a ring instead of a disc;
// a light within 3 degrees of the view axis is a disc (or ring) at the centre.
// An empty light list draws nothing. Pixels away from the gizmo and its labels are
// left exactly as they were.
// Throws std::invalid_argument for a buffer whose size does not match, a non-positive
// size or a bad scale.
void drawLightOverlay(std::vector<std::uint8_t>& rgb, int width, int height, const std::vector<Light>& lights,
                      const OverlayOptions& options);

}  // namespace keylight
