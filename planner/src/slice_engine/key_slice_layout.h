#ifndef KEYLIGHT_PLANNER_KEY_SLICE_LAYOUT_H
#define KEYLIGHT_PLANNER_KEY_SLICE_LAYOUT_H
// The argument layout that the OpenCL key-slice kernel (key_slice.cl) and its host
// (opencl_engine.cpp) share: the slots of the view's scalar parameters and of each
// direction's inputs and outputs. Plain #defines, so that it compiles as C++ and as
// OpenCL C; the program is objective_math.h, this file and key_slice.cl, in that order.

// Doubles of the view (`view_d`).
#define KL_VD_SX 0         // projection scale x (1 / (tan_half W / H))
#define KL_VD_SY 1         // projection scale y (1 / tan_half)
#define KL_VD_TOLERANCE 2  // caster window in front of the depth buffer, world units
#define KL_VD_THICKNESS 3  // caster window behind it
#define KL_VD_BOX_LO 4     // 3 values: the volume's box
#define KL_VD_BOX_HI 7     // 3 values
#define KL_VD_VOXEL 10     // the smallest spacing
#define KL_VD_MIN_CONTRAST2 11
#define KL_VD_MIN_LENGTH_PX 12
#define KL_VD_ALPHA 13
#define KL_VD_N0_PER_SQRT_PX 14
#define KL_VD_FISHER_Z 15
#define KL_VD_SILHOUETTE_MIN_COS 16
#define KL_VD_COUNT 17

// Ints of the view (`view_i`).
#define KL_VI_W 0
#define KL_VI_H 1
#define KL_VI_BINS 2        // occupied normal-table bins
#define KL_VI_FOREGROUND 3  // F, foreground pixels
#define KL_VI_AERIAL 4      // A, aerial pixels
#define KL_VI_TANGENT_PLANE 5
#define KL_VI_GATE 6
#define KL_VI_FISHER_GUARD 7
#define KL_VI_SHADOW_AMOUNT 8  // 0 none, 1 pair count, 2 effective pair count
#define KL_VI_AERIAL_CLAMP 9
#define KL_VI_AERIAL_FISHER 10
#define KL_VI_COUNT 11

// Doubles of each direction (`dir_d`, KL_DD_COUNT per direction).
#define KL_DD_TO_LIGHT 0  // 3 values: world
#define KL_DD_L_EYE 3     // 3 values: eye coordinates of to_light (the march's)
#define KL_DD_LE 6        // 3 values: the node's eye vector (the normal table's)
#define KL_DD_COUNT 9

// Per direction, the basis weights (`dir_beta`, float) and the bases they use
// (`dir_used`, int), KL_MAX_BASES each, and the used count in `dir_n_used`.
#define KL_MAX_BASES 13

// Doubles written per direction (`out_d`): the terms.
#define KL_OUT_LOCAL 0
#define KL_OUT_SHADOW 1
#define KL_OUT_AERIAL 2
#define KL_OUT_KEY 3
#define KL_OUT_COUNT 4
// Ints written per direction (`out_i`): shadow pairs, aerial pixels.
#define KL_OUT_PAIRS 0
#define KL_OUT_AERIAL_PIXELS 1
#define KL_OUT_I_COUNT 2

#endif
