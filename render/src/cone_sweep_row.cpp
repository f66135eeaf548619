// Highway's run-time dispatch: this file is compiled once per target by foreach_target.h.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "cone_sweep_row.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep

#include <hwy/highway.h>

#include "cone_sweep_row.h"

#include <keylight/render/light_sweep_math.h>

#include <algorithm>
#include <cstring>

HWY_BEFORE_NAMESPACE();
namespace keylight::detail {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;
namespace lsm = keylight::light_sweep_math;

// light_sweep_math.h's kl_exp_non_positive in vector lanes, operation for operation (the
// same constants, the same order, no fused multiply-add), so that every instruction set
// and the OpenCL light sweep give the same floats: x = n ln 2 + r, a degree-6 polynomial
// for e^r, 2^n through the exponent bits; rounding to nearest for x <= 0 takes one
// truncating conversion.
template <class D, class V>
HWY_INLINE V ExpNonPositive(D d, V x) {
  const hn::RebindToSigned<D> di;
  x = hn::Max(x, hn::Set(d, lsm::kl_exp_floor));
  const auto truncated = hn::ConvertTo(di, hn::Sub(hn::Set(d, 0.5f), hn::Mul(x, hn::Set(d, lsm::kl_exp_log2e))));
  const V n = hn::Neg(hn::ConvertTo(d, truncated));
  const V r =
      hn::Sub(hn::Sub(x, hn::Mul(n, hn::Set(d, lsm::kl_exp_ln2_hi))), hn::Mul(n, hn::Set(d, lsm::kl_exp_ln2_lo)));
  V p = hn::Set(d, 1.0f / 720.0f);
  for (const float c : {1.0f / 120.0f, 1.0f / 24.0f, 1.0f / 6.0f, 0.5f, 1.0f, 1.0f})
    p = hn::Add(hn::Mul(p, r), hn::Set(d, c));
  const auto bits = hn::ShiftLeft<23>(hn::Add(hn::ConvertTo(di, n), hn::Set(di, 127)));
  return hn::Mul(p, hn::BitCast(d, bits));
}

void ConeSweepRowImpl(const float* prev_ill, const std::ptrdiff_t* offsets, const float* weights, int taps,
                      const float* cur_tau, const float* prev_tau, const BilinearTaps& here, const BilinearTaps& there,
                      float half_ds, float* out, int n) {
  const hn::ScalableTag<float> d;
  const int lanes = static_cast<int>(hn::Lanes(d));
  for (int i0 = 0; i0 < n; i0 += lanes) {
    auto acc = hn::Zero(d);
    for (int t = 0; t < taps; ++t)
      acc = hn::Add(acc, hn::Mul(hn::Set(d, weights[t]), hn::LoadU(d, prev_ill + i0 + offsets[t])));
    auto tau = hn::Zero(d);
    for (int t = 0; t < 4; ++t)
      tau = hn::Add(tau, hn::Add(hn::Mul(hn::Set(d, here.w[t]), hn::LoadU(d, cur_tau + i0 + here.at[t])),
                                 hn::Mul(hn::Set(d, there.w[t]), hn::LoadU(d, prev_tau + i0 + there.at[t]))));
    const auto lit = hn::Mul(acc, ExpNonPositive(d, hn::Mul(hn::Set(d, -half_ds), tau)));
    if (i0 + lanes <= n) {
      hn::StoreU(lit, d, out + i0);
    } else {
      HWY_ALIGN float tail[hn::MaxLanes(d)];
      hn::Store(lit, d, tail);
      std::memcpy(out + i0, tail, sizeof(float) * static_cast<std::size_t>(n - i0));
    }
  }
}

// One slice's bilinear read in lanes: light_sweep_math.h's kl_sample_light_slice, operation
// for operation (clamp, truncate, the last cell's index, two lerps along b, one along c),
// the four taps gathered from the padded slice (node (0, 0) at `slice`).
template <class D, class V>
HWY_INLINE V SampleSliceLanes(D d, const float* slice, int row_stride, int nb, int nc, V ub, V uc) {
  const hn::RebindToSigned<D> di;
  ub = hn::Min(hn::Max(ub, hn::Zero(d)), hn::Set(d, static_cast<float>(nb - 1)));
  uc = hn::Min(hn::Max(uc, hn::Zero(d)), hn::Set(d, static_cast<float>(nc - 1)));
  const auto ib = hn::Min(hn::ConvertTo(di, ub), hn::Set(di, nb - 2));
  const auto ic = hn::Min(hn::ConvertTo(di, uc), hn::Set(di, nc - 2));
  const V fb = hn::Sub(ub, hn::ConvertTo(d, ib)), fc = hn::Sub(uc, hn::ConvertTo(d, ic));
  const auto at = hn::Add(ib, hn::Mul(ic, hn::Set(di, row_stride)));
  const V p00 = hn::GatherIndex(d, slice, at), p01 = hn::GatherIndex(d, slice + 1, at);
  const V p10 = hn::GatherIndex(d, slice + row_stride, at), p11 = hn::GatherIndex(d, slice + row_stride + 1, at);
  const V r0 = hn::Add(p00, hn::Mul(hn::Sub(p01, p00), fb));
  const V r1 = hn::Add(p10, hn::Mul(hn::Sub(p11, p10), fb));
  return hn::Add(r0, hn::Mul(hn::Sub(r1, r0), fc));
}

void SweptSlabLookupImpl(const float* ga, const float* gb, const float* gc, int n, const SweptSlab& slab, float* out) {
  const hn::ScalableTag<float> d;
  const int lanes = static_cast<int>(hn::Lanes(d));
  const auto k0 = hn::Set(d, static_cast<float>(slab.k0)), top = hn::Set(d, static_cast<float>(slab.na - 1));
  for (int j = 0; j < n; j += lanes) {
    const auto a = hn::Min(hn::Max(hn::LoadU(d, ga + j), hn::Zero(d)), top);
    const auto b = hn::LoadU(d, gb + j), c = hn::LoadU(d, gc + j);
    const auto s0 =
        SampleSliceLanes(d, slab.lower, slab.row_stride, slab.nb, slab.nc, hn::Sub(b, hn::Set(d, slab.lower_offset[0])),
                         hn::Sub(c, hn::Set(d, slab.lower_offset[1])));
    const auto s1 =
        SampleSliceLanes(d, slab.upper, slab.row_stride, slab.nb, slab.nc, hn::Sub(b, hn::Set(d, slab.upper_offset[0])),
                         hn::Sub(c, hn::Set(d, slab.upper_offset[1])));
    const auto ill = hn::Add(s0, hn::Mul(hn::Sub(s1, s0), hn::Sub(a, k0)));
    if (j + lanes <= n)
      hn::StoreU(ill, d, out + j);
    else
      hn::BlendedStore(ill, hn::FirstN(d, static_cast<std::size_t>(n - j)), d, out + j);
  }
}

}  // namespace HWY_NAMESPACE
}  // namespace keylight::detail
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace keylight::detail {
HWY_EXPORT(ConeSweepRowImpl);
HWY_EXPORT(SweptSlabLookupImpl);

void coneSweepRow(const float* prev_ill, const std::ptrdiff_t* offsets, const float* weights, int taps,
                  const float* cur_tau, const float* prev_tau, const BilinearTaps& here, const BilinearTaps& there,
                  float half_ds, float* out, int n) {
  HWY_DYNAMIC_DISPATCH(ConeSweepRowImpl)
  (prev_ill, offsets, weights, taps, cur_tau, prev_tau, here, there, half_ds, out, n);
}

void sweptSlabLookup(const float* ga, const float* gb, const float* gc, int n, const SweptSlab& slab, float* out) {
  HWY_DYNAMIC_DISPATCH(SweptSlabLookupImpl)(ga, gb, gc, n, slab, out);
}
}  // namespace keylight::detail
#endif  // HWY_ONCE
