#pragma once
// The sub-pixel phases of one view: the camera moved sideways by a fraction of a planner
// pixel, its eye frame unchanged, so every light direction (lon, lat) is the same world
// direction in every phase and only the places where the pixels sample the volume move.
//
// Why: the key-light objective's pixel statistics (Eqs. 8-10 correlate over tens to
// hundreds of pixels, with pixel-sized thresholds) alias on the planner's pixel grid. Half
// a pixel of camera motion moves the accurate planner's key by 7-79 deg on the shared
// data; the objective averaged over 16 phases gives the same optimum for two interleaved
// phase sets on six of eight volumes and within one n = 5 grid step on the other two
// (docs/stability.md, section 4). keylight plan --phases M plans the key on the mean over
// M^2 phases (key_search.h).

#include <keylight/camera_paths/camera.h>
#include <keylight/planner/view_context.h>
#include <keylight/render/classified_volume.h>

#include <glm/glm.hpp>

#include <span>
#include <vector>

namespace keylight {

// The phases (a, b) / m of an m x m grid of sub-pixel offsets, a, b in [0, m), a fastest;
// {(0, 0)} for m = 1. Throws std::invalid_argument for m < 1.
std::vector<glm::dvec2> subpixelPhases(int m);

// The camera moved by pan_px pixels (x right, y up in the eye frame) of an image
// `image_height_px` pixels high, measured at the focal distance; the view direction, the
// up vector and the view angle stay.
Camera pannedCamera(const Camera& camera, glm::dvec2 pan_px, int image_height_px);

// One view per phase of subpixelPhases(m), in that order; view 0 is the unpanned camera's
// (the same view as makeViewContext(volume, camera, settings), bit for bit).
std::vector<ViewContext> makePhaseViews(const ClassifiedVolume& volume, const Camera& camera,
                                        const ViewContextSettings& settings, int m);

// Whether the views share one eye frame, so that a light direction (lon, lat) is one world
// direction in all of them: the frames' axes agree to 1e-9 (a panned camera's frame is
// recomputed from moved points, so it may differ from the unpanned one in the last bits).
bool shareEyeFrame(std::span<const ViewContext> views);

}  // namespace keylight
