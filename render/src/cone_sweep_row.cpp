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

}  // namespace HWY_NAMESPACE
}  // namespace keylight::detail
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace keylight::detail {
HWY_EXPORT(ConeSweepRowImpl);

void coneSweepRow(const float* prev_ill, const std::ptrdiff_t* offsets, const float* weights, int taps,
                  const float* cur_tau, const float* prev_tau, const BilinearTaps& here, const BilinearTaps& there,
                  float half_ds, float* out, int n) {
  HWY_DYNAMIC_DISPATCH(ConeSweepRowImpl)
  (prev_ill, offsets, weights, taps, cur_tau, prev_tau, here, there, half_ds, out, n);
}
}  // namespace keylight::detail
#endif  // HWY_ONCE
