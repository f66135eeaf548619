#pragma once
// The simplified evaluator's shadow marches in vector lanes (Eq. 8's caster search against
// the depth buffer), vectorised with Google Highway and dispatched at run time to the
// widest instruction set the machine has. Internal to the planner.

#include "kernels/shadow_march.h"

namespace keylight::kernels {

// kernels::shadowMarchRays for many rays at once where the machine has vectors of four
// doubles or more (AVX2, AVX-512; ray by ray elsewhere): one ray per lane, one step of every lane
// per iteration, a finished lane taking the next ray. Each lane does what the scalar march
// (objective_math.h's kl_shadow_march) does, step for step: the running sum e += de, IEEE
// add, multiply, divide, compare and truncate, no multiply-add (the file builds with
// -ffp-contract=off), so every ray's outcome is the scalar march's bit for bit on every
// instruction set (tests/planner/test_objectives.cpp holds every target to the reference).
// wedge_maps null: no early stop.
void shadowMarchRaysInLanes(const MarchRays& rays, const float* depth_buffer, const float* wedge_maps, int W, int H,
                            double sx, double sy, double tolerance, double thickness, MarchHits* hits);

// kernels::shadowContourRays (the contour pass and the rays' set-up of one light direction)
// a foreground pixel per lane, on every instruction set; the same rays, in the same
// order, bit for bit. grad_x and grad_y hold MarchRays::kPadding entries past fg.count.
void shadowContourRaysInLanes(const ForegroundPixels& fg, const float* grad_x, const float* grad_y,
                              double min_contrast2, const ShadowMarchFrame& f, int pixels, MarchRays* rays,
                              double* ray_pixel);

}  // namespace keylight::kernels
