// The simplified key objective (section 5) at many directions of one view: one work-item
// per direction, which walks the view's tables in the order SimplifiedEvaluator::evaluate()
// does. The per-element math is objective_math.h's (prepended, with key_slice_layout.h, by
// the host). Neighbouring work-items read the same table entries at the same time (one
// broadcast on a GPU); each direction's shadow pairs and aerial contrasts go to scratch
// slots interleaved by direction (slot i of direction d at i * n + d), so that those
// writes and reads coalesce. No barrier, no work-group sum: every sum runs in the CPU's
// order, so the terms differ from the CPU's only where a math function (pow, log1p,
// tanh, atanh, exp) rounds differently.

typedef struct {
  double r, ess;  // weighted Pearson r; Kish's effective size of the weights
} KlPearson;

// weightedPearson (weighted_stats.cpp) over `count` entries x[i sx], y[i sy], w[i sw]
// (entries with w <= 0 skipped; the kernel marks non-pairs with w = -1): the weighted
// means, the largest deviations (rounding noise: r = 0), the centred sums of the
// deviations scaled to [-1, 1]; and the sums of w / max(w), for the effective size.
static KlPearson kl_pearson(__global const double* x, int sx, __global const double* y, int sy,
                            __global const double* w, int sw, int count) {
  KlPearson out;
  out.r = 0.0, out.ess = 0.0;
  double scale = 0.0;
  for (int i = 0; i < count; ++i) scale = kl_maxd(scale, w[i * sw]);
  if (scale == 0.0) return out;
  double s_w = 0.0, s_ww = 0.0, s_wx = 0.0, s_wy = 0.0, ax = 0.0, ay = 0.0;
  for (int i = 0; i < count; ++i) {
    const double wi_raw = w[i * sw];
    if (!(wi_raw > 0.0)) continue;
    const double wi = wi_raw / scale, xi = x[i * sx], yi = y[i * sy];
    s_w += wi, s_ww += wi * wi;
    s_wx += wi * xi, s_wy += wi * yi;
    ax = kl_maxd(ax, fabs(xi)), ay = kl_maxd(ay, fabs(yi));
  }
  out.ess = s_ww > 0.0 ? s_w * s_w / s_ww : 0.0;
  if (!(s_w > 0.0)) return out;
  // Only values near the largest double overflow a sum: then sum them divided by the
  // largest |value|, as meanOf does.
  const int x_over = !(fabs(s_wx) < HUGE_VAL), y_over = !(fabs(s_wy) < HUGE_VAL);
  double s_x1 = 0.0, s_y1 = 0.0;
  if (x_over || y_over)
    for (int i = 0; i < count; ++i) {
      const double wi_raw = w[i * sw];
      if (!(wi_raw > 0.0)) continue;
      if (x_over) s_x1 += wi_raw / scale * (x[i * sx] / ax);
      if (y_over) s_y1 += wi_raw / scale * (y[i * sy] / ay);
    }
  const double mx = x_over ? kl_clampd(s_x1 / s_w, -1.0, 1.0) * ax : s_wx / s_w;
  const double my = y_over ? kl_clampd(s_y1 / s_w, -1.0, 1.0) * ay : s_wy / s_w;
  double dxm = 0.0, dym = 0.0;
  for (int i = 0; i < count; ++i) {
    if (!(w[i * sw] > 0.0)) continue;
    dxm = kl_maxd(dxm, fabs(x[i * sx] - mx)), dym = kl_maxd(dym, fabs(y[i * sy] - my));
  }
  if (kl_pearson_spread_too_small(dxm, ax) || kl_pearson_spread_too_small(dym, ay)) return out;
  double sxx = 0.0, syy = 0.0, sxy = 0.0;
  for (int i = 0; i < count; ++i) {
    const double wi_raw = w[i * sw];
    if (!(wi_raw > 0.0)) continue;
    const double wi = wi_raw / scale;
    const double dx = (x[i * sx] - mx) / dxm, dy = (y[i * sy] - my) / dym;
    sxx += wi * dx * dx, syy += wi * dy * dy, sxy += wi * dx * dy;
  }
  out.r = kl_pearson_of_sums(sxx, syy, sxy);
  return out;
}

// Eq. 7 from the normal table: per bin the weight of the light, per used basis the sum
// over bins of weight x bin sum (in float, in bin order, for the tangent-plane reading),
// then the basis weights.
static double kl_local_term(__global const int* view_i, __global const double* view_d, __global const float* bin_n,
                            __global const float* bin_sum, const float* beta, const int* used, int n_used, double lex,
                            double ley, double lez) {
  const int bins = view_i[KL_VI_BINS];
  double c_local = 0.0;
  if (view_i[KL_VI_TANGENT_PLANE]) {
    const float lx = (float)lex, ly = (float)ley, lz = (float)lez;
    const int gate = view_i[KL_VI_GATE];
    float total[KL_MAX_BASES];
    for (int j = 0; j < n_used; ++j) total[j] = 0.0f;
    for (int b = 0; b < bins; ++b) {
      const float wb = kl_view_axis_tangent_weight(bin_n[b], bin_n[bins + b], bin_n[2 * bins + b], lx, ly, lz, gate);
      for (int j = 0; j < n_used; ++j) total[j] += wb * bin_sum[used[j] * bins + b];
    }
    for (int j = 0; j < n_used; ++j) c_local += beta[j] * (double)total[j];
  } else {
    for (int b = 0; b < bins; ++b) {
      const double wb = kl_view_axis_weight(bin_n[b], bin_n[bins + b], bin_n[2 * bins + b], lex, ley, lez,
                                            view_i[KL_VI_GATE], 0, view_d[KL_VD_SILHOUETTE_MIN_COS]);
      if (wb == 0.0) continue;
      double sum = 0.0;
      for (int j = 0; j < n_used; ++j) sum += beta[j] * bin_sum[used[j] * bins + b];
      c_local += wb * sum;
    }
  }
  return c_local;
}

__kernel void key_slice(__global const double* view_d, __global const int* view_i, __global const float* bin_n,
                        __global const float* bin_sum, __global const int* fg_pixel, __global const float* fg_grad_x,
                        __global const float* fg_grad_y, __global const float* fg_lum, __global const float* fg_t,
                        __global const float* fg_depth, __global const double* fg_step, __global const double* fg_eye,
                        __global const double* fg_world, __global const float* depth_buffer,
                        __global const float* wedge_maps, __global const double* aerial_d,
                        __global const float* aerial_n, __global const float* aerial_veil,
                        __global const float* aerial_ill, __global const double* dir_d,
                        __global const float* dir_beta, __global const int* dir_used, __global const int* dir_n_used,
                        int n, __global double* scratch, __global double* out_d, __global int* out_i) {
  const int d = get_global_id(0);
  if (d >= n) return;
  const int W = view_i[KL_VI_W], H = view_i[KL_VI_H];
  const int F = view_i[KL_VI_FOREGROUND], A = view_i[KL_VI_AERIAL];
  const int pixels = W * H;
  float beta[KL_MAX_BASES];
  int used[KL_MAX_BASES];
  const int n_used = dir_n_used[d];
  for (int j = 0; j < n_used; ++j) used[j] = dir_used[d * KL_MAX_BASES + j], beta[j] = dir_beta[d * KL_MAX_BASES + j];
  __global const double* dd = dir_d + (size_t)d * KL_DD_COUNT;
  const double tlx = dd[KL_DD_TO_LIGHT], tly = dd[KL_DD_TO_LIGHT + 1], tlz = dd[KL_DD_TO_LIGHT + 2];
  const double lx = dd[KL_DD_L_EYE], ly = dd[KL_DD_L_EYE + 1], lz = dd[KL_DD_L_EYE + 2];

  const double c_local =
      kl_local_term(view_i, view_d, bin_n, bin_sum, beta, used, n_used, dd[KL_DD_LE], dd[KL_DD_LE + 1], dd[KL_DD_LE + 2]);

  // C_shadow (Eqs. 8-9): every foreground pixel whose interpolated Ill gradient is a
  // contour marches toward the light; its pair (or none: weight -1) goes to its slot.
  const double sx = view_d[KL_VD_SX], sy = view_d[KL_VD_SY];
  const double tolerance = view_d[KL_VD_TOLERANCE], thickness = view_d[KL_VD_THICKNESS];
  const double offset = 2.0 * view_d[KL_VD_VOXEL];
  const double wox = offset * tlx, woy = offset * tly, woz = offset * tlz;
  const double eox = offset * lx, eoy = offset * ly, eoz = offset * lz;
  __global const float* wedge = lz < 0.0 ? wedge_maps : 0;
  __global double* s_ds = scratch + d;
  __global double* s_dv = s_ds + (size_t)F * n;
  __global double* s_w = s_dv + (size_t)F * n;
  __global double* s_logc = s_w + (size_t)F * n;
  int pairs = 0;
  for (int i = 0; i < F; ++i) {
    float gxf = 0.0f, gyf = 0.0f;
    for (int j = 0; j < n_used; ++j) {
      gxf += beta[j] * fg_grad_x[used[j] * F + i];
      gyf += beta[j] * fg_grad_y[used[j] * F + i];
    }
    s_w[(size_t)i * n] = -1.0;
    const double gx = gxf, gy = gyf;
    if (gx * gx + gy * gy < view_d[KL_VD_MIN_CONTRAST2]) continue;
    const double step = fg_step[i];
    const double ex = fg_eye[i] + eox, ey = fg_eye[F + i] + eoy, ez = fg_eye[2 * F + i] + eoz;
    const int steps = kl_steps_inside_box(fg_world[i] + wox, fg_world[F + i] + woy, fg_world[2 * F + i] + woz, tlx,
                                          tly, tlz, step, view_d[KL_VD_BOX_LO], view_d[KL_VD_BOX_LO + 1],
                                          view_d[KL_VD_BOX_LO + 2], view_d[KL_VD_BOX_HI], view_d[KL_VD_BOX_HI + 1],
                                          view_d[KL_VD_BOX_HI + 2]);
    const int octant = kl_march_octant(ex, ey, ez, lx, ly, lz, sx, sy, W, H);
    double qx, qy, qz;
    if (!kl_shadow_march(ex, ey, ez, step * lx, step * ly, step * lz, steps, depth_buffer,
                         wedge ? wedge + (size_t)octant * pixels : 0, W, H, sx, sy, tolerance, thickness, &qx, &qy,
                         &qz))
      continue;
    const int p = fg_pixel[i];
    double ds, dv;
    if (!kl_shadow_pair(qx, qy, qz, p % W, p / W, fg_depth[i], view_d[KL_VD_MIN_LENGTH_PX], &ds, &dv)) continue;
    double lum = 0.0;
    for (int j = 0; j < n_used; ++j) lum += beta[j] * fg_lum[used[j] * F + i];
    s_ds[(size_t)i * n] = ds, s_dv[(size_t)i * n] = dv;
    s_w[(size_t)i * n] = kl_shadow_pair_weight(fg_t[i], sqrt(gx * gx + gy * gy), lum);
    ++pairs;
  }
  const KlPearson sp = kl_pearson(s_ds, n, s_dv, n, s_w, n, F);
  const double r_shadow = fabs(sp.r);
  const double guarded =
      view_i[KL_VI_FISHER_GUARD] ? kl_fisher_lower_bound(r_shadow, sp.ess, view_d[KL_VD_FISHER_Z]) : r_shadow;
  const int amount = view_i[KL_VI_SHADOW_AMOUNT];
  const double n_amount = amount == 1 ? (double)pairs : (amount == 2 ? sp.ess : 0.0);
  const double shadow = guarded * kl_shadow_amount_factor(n_amount, F, amount, view_d[KL_VD_N0_PER_SQRT_PX]);

  // C_aerial (Eq. 10): the veil and the surface's Ill interpolated from the basis.
  const float lfx = (float)tlx, lfy = (float)tly, lfz = (float)tlz;
  for (int a = 0; a < A; ++a) {
    double veil = 0.0, surface_ill = 0.0;
    for (int j = 0; j < n_used; ++j) {
      veil += beta[j] * aerial_veil[used[j] * A + a];
      surface_ill += beta[j] * aerial_ill[used[j] * A + a];
    }
    const float ratio = kl_diffuse_ratio(aerial_n[a], aerial_n[A + a], aerial_n[2 * A + a], lfx, lfy, lfz);
    s_logc[(size_t)a * n] = kl_aerial_log_contrast(veil, surface_ill, ratio, aerial_d[2 * A + a]);
  }
  const KlPearson ap = kl_pearson(aerial_d, 1, s_logc, n, aerial_d + A, 1, A);
  double aerial = ap.r;
  if (view_i[KL_VI_AERIAL_CLAMP]) aerial = kl_maxd(0.0, aerial);
  if (view_i[KL_VI_AERIAL_FISHER])
    aerial = copysign(kl_fisher_lower_bound(fabs(aerial), ap.ess, view_d[KL_VD_FISHER_Z]), aerial);

  __global double* o = out_d + (size_t)d * KL_OUT_COUNT;
  o[KL_OUT_LOCAL] = c_local, o[KL_OUT_SHADOW] = shadow, o[KL_OUT_AERIAL] = aerial;
  o[KL_OUT_KEY] = kl_key_objective(c_local, shadow, aerial, view_d[KL_VD_ALPHA]);
  out_i[(size_t)d * KL_OUT_I_COUNT + KL_OUT_PAIRS] = pairs;
  out_i[(size_t)d * KL_OUT_I_COUNT + KL_OUT_AERIAL_PIXELS] = A;
}
