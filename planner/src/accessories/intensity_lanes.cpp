// Highway's run-time dispatch: this file is compiled once per target by foreach_target.h.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "accessories/intensity_lanes.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep

#include <hwy/highway.h>

#include "accessories/intensity_lanes.h"

HWY_BEFORE_NAMESPACE();
namespace keylight::accessory {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// The four lanes as kIntensityLanes / Lanes(d) vectors (one on 256-bit and wider
// targets, two on 128-bit ones; a scalable target narrower than that takes the scalar
// code's loop one lane per vector).
using D = hn::CappedTag<double, kIntensityLanes>;
constexpr std::size_t kMaxVectors = kIntensityLanes;

void DetailPerceptibilityLanesImpl(const double* pw, const double* base, const double* vec, std::size_t n,
                                   const double* intensity, const double* total, double* p) {
  const D d;
  const std::size_t N = hn::Lanes(d), V = kIntensityLanes / N;
  hn::Vec<D> sum[kMaxVectors], level[kMaxVectors], denominator[kMaxVectors];
  for (std::size_t v = 0; v < V; ++v) {
    sum[v] = hn::Zero(d);
    level[v] = hn::LoadU(d, intensity + v * N);
    denominator[v] = hn::LoadU(d, total + v * N);
  }
  for (std::size_t i = 0; i < n; ++i) {
    const auto bx = hn::Set(d, base[2 * i]), by = hn::Set(d, base[2 * i + 1]);
    const auto cx = hn::Set(d, vec[2 * i]), cy = hn::Set(d, vec[2 * i + 1]), w = hn::Set(d, pw[i]);
    for (std::size_t v = 0; v < V; ++v) {
      // kernels::detailPerceptibilityTerm: pw sqrt(vx^2 + vy^2) / total, vx = bx + I cx.
      const auto vx = hn::Add(bx, hn::Mul(level[v], cx)), vy = hn::Add(by, hn::Mul(level[v], cy));
      const auto length = hn::Sqrt(hn::Add(hn::Mul(vx, vx), hn::Mul(vy, vy)));
      sum[v] = hn::Add(sum[v], hn::Div(hn::Mul(w, length), denominator[v]));
    }
  }
  for (std::size_t v = 0; v < V; ++v) hn::StoreU(sum[v], d, p + v * N);
}

// std::max(a, b) as the scalar code writes it, a < b ? b : a (Highway's Max differs on NaN).
HWY_INLINE hn::Vec<D> MaxAsScalar(hn::Vec<D> a, hn::Vec<D> b) { return hn::IfThenElse(hn::Lt(a, b), b, a); }

void PearsonPassesLanesImpl(const double* y, const std::uint32_t* index, const double* wi, const double* wdx,
                            std::size_t m, double* sw_out, double* swy, double* max_y, double* dy_max, double* syy,
                            double* sxy, bool* finite) {
  const D d;
  const std::size_t N = hn::Lanes(d), V = kIntensityLanes / N;
  constexpr std::size_t L = kIntensityLanes;
  hn::Vec<D> s1[kMaxVectors], mx[kMaxVectors], my[kMaxVectors], dm[kMaxVectors], s2[kMaxVectors], s3[kMaxVectors];
  hn::Mask<D> ok[kMaxVectors];
  for (std::size_t v = 0; v < V; ++v) {
    s1[v] = mx[v] = dm[v] = s2[v] = s3[v] = hn::Zero(d);
    ok[v] = hn::FirstN(d, N);
  }
  double sw = 0.0;
  for (std::size_t j = 0; j < m; ++j) {
    const double* yj = y + static_cast<std::size_t>(index[j]) * L;
    sw += wi[j];
    const auto w = hn::Set(d, wi[j]);
    for (std::size_t v = 0; v < V; ++v) {
      const auto yi = hn::LoadU(d, yj + v * N);
      ok[v] = hn::And(ok[v], hn::IsFinite(yi));
      s1[v] = hn::Add(s1[v], hn::Mul(w, yi));
      mx[v] = MaxAsScalar(mx[v], hn::Abs(yi));
    }
  }
  const auto total = hn::Set(d, sw);
  for (std::size_t v = 0; v < V; ++v) my[v] = hn::Div(s1[v], total);
  for (std::size_t j = 0; j < m; ++j) {
    const double* yj = y + static_cast<std::size_t>(index[j]) * L;
    for (std::size_t v = 0; v < V; ++v) dm[v] = MaxAsScalar(dm[v], hn::Abs(hn::Sub(hn::LoadU(d, yj + v * N), my[v])));
  }
  for (std::size_t j = 0; j < m; ++j) {
    const double* yj = y + static_cast<std::size_t>(index[j]) * L;
    const auto w = hn::Set(d, wi[j]), wx = hn::Set(d, wdx[j]);
    for (std::size_t v = 0; v < V; ++v) {
      const auto dy = hn::Div(hn::Sub(hn::LoadU(d, yj + v * N), my[v]), dm[v]);
      s2[v] = hn::Add(s2[v], hn::Mul(hn::Mul(w, dy), dy));
      s3[v] = hn::Add(s3[v], hn::Mul(wx, dy));
    }
  }
  *sw_out = sw;
  for (std::size_t v = 0; v < V; ++v) {
    hn::StoreU(s1[v], d, swy + v * N);
    hn::StoreU(mx[v], d, max_y + v * N);
    hn::StoreU(dm[v], d, dy_max + v * N);
    hn::StoreU(s2[v], d, syy + v * N);
    hn::StoreU(s3[v], d, sxy + v * N);
    std::uint8_t bits[8] = {};
    hn::StoreMaskBits(d, ok[v], bits);
    for (std::size_t l = 0; l < N; ++l) finite[v * N + l] = (bits[0] >> l) & 1u;
  }
}

}  // namespace HWY_NAMESPACE
}  // namespace keylight::accessory
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace keylight::accessory {
HWY_EXPORT(DetailPerceptibilityLanesImpl);
HWY_EXPORT(PearsonPassesLanesImpl);

void detailPerceptibilityLanes(const double* pw, const double* base, const double* vec, std::size_t n,
                               const double* intensity, const double* total, double* p) {
  HWY_DYNAMIC_DISPATCH(DetailPerceptibilityLanesImpl)(pw, base, vec, n, intensity, total, p);
}

void pearsonPassesLanes(const double* y, const std::uint32_t* index, const double* wi, const double* wdx, std::size_t m,
                        double* sw_out, double* swy, double* max_y, double* dy_max, double* syy, double* sxy,
                        bool* finite) {
  HWY_DYNAMIC_DISPATCH(PearsonPassesLanesImpl)(y, index, wi, wdx, m, sw_out, swy, max_y, dy_max, syy, sxy, finite);
}
}  // namespace keylight::accessory
#endif  // HWY_ONCE
