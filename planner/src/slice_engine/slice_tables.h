#pragma once
// One view's simplified-evaluator tables as the flat arrays that a device backend uploads
// (the layout of key_slice_layout.h), and one batch of directions' inputs. Internal to
// the planner.

#include <keylight/camera_paths/camera.h>
#include <keylight/planner/simplified_evaluator.h>

#include <span>
#include <vector>

namespace keylight {

struct SliceTables {
  std::vector<double> view_d;  // KL_VD_*
  std::vector<int> view_i;     // KL_VI_*
  // Normal table: bin normals (x, then y, then z: bins each) and per basis the sums.
  std::vector<float> bin_n, bin_sum;
  // Foreground pixels: index, per basis (F each) the Ill gradients and the luminance,
  // transmittance and depth; march step; surface in eye and world coordinates (x, y, z
  // blocks of F).
  std::vector<int> fg_pixel;
  std::vector<float> fg_grad_x, fg_grad_y, fg_lum, fg_t, fg_depth;
  std::vector<double> fg_step, fg_eye, fg_world;
  std::vector<float> depth_buffer, wedge_maps;  // W x H; the 8 octants' W x H maps
  // Aerial pixels: dep, weight, transmittance (A each); surface normal (x, y, z blocks);
  // per basis the veil and the surface's Ill.
  std::vector<double> aerial_d;
  std::vector<float> aerial_n, aerial_veil, aerial_ill;

  static SliceTables of(const SimplifiedEvaluator& evaluator);
};

// The per-direction inputs of a batch (KL_DD_* doubles, KL_MAX_BASES weights and bases).
struct SliceDirections {
  std::vector<double> dir_d;
  std::vector<float> beta;
  std::vector<int> used, n_used;
  static SliceDirections of(const SimplifiedEvaluator& evaluator, std::span<const LonLat> directions);
};

}  // namespace keylight
