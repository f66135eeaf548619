// The light volume of one directional light on the device (render/light_volume.h,
// buildLightVolume), and its lookup at the planner's samples (sweepShadingIlluminance):
// the sweeps of the lights that share a sweep axis run slice by slice together, one
// launch of cone_sweep_slices per slice with one work-item per node and light, every
// decision that is the same for all nodes (the taps, the upstream node, the extinction
// taps) made once on the host (render/cone_sweep.h), and
// the arithmetic light_sweep_math.h's, in the order the CPU's row kernel sums. The CPU
// reads its slices from padded buffers (Ill 1 and extinction 0 outside the grid); here a
// read outside the grid gives those values, so the two compute the same floats.

// Ill of the previous slice at node (ib, ic), 1 outside the grid (nothing attenuates there).
static float kl_sweep_ill(__global const float* slice, int nb, int nc, int ib, int ic) {
  return (ib >= 0 && ic >= 0 && ib < nb && ic < nc) ? slice[ic * nb + ib] : 1.0f;
}
// Extinction of a slice at node (ib, ic), 0 outside the grid.
static float kl_sweep_tau(__global const float* slice, int nb, int nc, int ib, int ic) {
  return (ib >= 0 && ic >= 0 && ib < nb && ic < nc) ? slice[ic * nb + ib] : 0.0f;
}

// Step k of the sweeps of several lights that share a sweep axis (so their volumes have
// the same nb x nc slices): work-item (ib, ic, d) computes node (ib, ic) of light d's
// slice (ConeSweepStep), its volume at d * nodes in `ill`. Per light and step, step_i
// holds 8 ints (slice, previous slice, upstream b and c, here b0 and c0, there b0 and
// c0) and step_f 8 floats (here's and there's bilinear weights); per light, max_taps
// cone taps (b, c offset pairs in spread_offset, weights in spread_weight; a light with
// fewer taps has zero weights after its own, which add nothing) and half its slice step.
__kernel void cone_sweep_slices(__global float* ill, long nodes, __global const float* tau, int nb, int nc, int na,
                                int k, __global const int* step_i, __global const float* step_f,
                                __global const int* spread_offset, __global const float* spread_weight, int max_taps,
                                __global const float* half_ds) {
  const int ib = get_global_id(0), ic = get_global_id(1), d = get_global_id(2);
  if (ib >= nb || ic >= nc) return;
  __global const int* si = step_i + ((long)d * (na - 1) + (k - 1)) * 8;
  __global const float* sf = step_f + ((long)d * (na - 1) + (k - 1)) * 8;
  const long slice_size = (long)nb * nc;
  __global float* volume = ill + d * nodes;
  __global const float* prev_ill = volume + si[1] * slice_size;
  __global const int* offset = spread_offset + 2 * (long)d * max_taps;
  __global const float* weight = spread_weight + (long)d * max_taps;
  float acc = 0.0f;
  for (int t = 0; t < max_taps; ++t)
    acc = acc + weight[t] * kl_sweep_ill(prev_ill, nb, nc, ib + si[2] + offset[2 * t], ic + si[3] + offset[2 * t + 1]);
  __global const float* cur_tau = tau + si[0] * slice_size;
  __global const float* prev_tau = tau + si[1] * slice_size;
  float sum_tau = 0.0f;
  for (int t = 0; t < 4; ++t) {
    const int db = t & 1, dc = t >> 1;
    sum_tau = sum_tau + (sf[t] * kl_sweep_tau(cur_tau, nb, nc, ib + si[4] + db, ic + si[5] + dc) +
                         sf[4 + t] * kl_sweep_tau(prev_tau, nb, nc, ib + si[6] + db, ic + si[7] + dc));
  }
  volume[si[0] * slice_size + ic * nb + ib] = acc * kl_exp_non_positive(-half_ds[d] * sum_tau);
}

// The shading illuminance at each sample (LightVolume::shadingIlluminanceAt): Ill read
// `toward` (offset_cells light-grid cells toward the light, world units) from the
// sample's position, trilinear in the volume, 1 outside the grid. position: 3 floats per
// sample; grid: origin (3), spacing (3), toward (3); dims along (a, b, c). The volume is
// the one at `volume` in `ill` (cone_sweep_slices' volumes one after the other).
__kernel void shading_lookup(__global const float* ill, long volume, __global const float* slice_offset, int a, int na, int nb,
                             int nc, __global const float* position, int count, double ox, double oy, double oz,
                             double sx, double sy, double sz, double tx, double ty, double tz, int dim_x, int dim_y,
                             int dim_z, __global float* out) {
  const int i = get_global_id(0);
  if (i >= count) return;
  const double gx = ((double)position[3 * i] + tx - ox) / sx;
  const double gy = ((double)position[3 * i + 1] + ty - oy) / sy;
  const double gz = ((double)position[3 * i + 2] + tz - oz) / sz;
  if (gx < 0.0 || gy < 0.0 || gz < 0.0 || gx > (double)(dim_x - 1) || gy > (double)(dim_y - 1) ||
      gz > (double)(dim_z - 1)) {
    out[i] = 1.0f;
    return;
  }
  const float g[3] = {(float)gx, (float)gy, (float)gz};
  const int b = (a + 1) % 3, c = (a + 2) % 3;
  out[i] = kl_sample_light_volume(ill + volume, slice_offset, na, nb, nc, g[a], g[b], g[c]);
}
