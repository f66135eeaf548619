#include <keylight/planner/accessory_lights.h>
#include <keylight/planner/perception.h>
#include <keylight/planner/weighted_stats.h>

#include "accessories/intensity_lanes.h"
#include "accessory_stages.h"
#include "kernels/accessory_terms.h"

#include <tbb/parallel_for.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <optional>
#include <span>
#include <stdexcept>

namespace keylight {
using namespace accessory;
namespace {

// weightedPearson(x, y, w) (weighted_stats.h) for many y against one x and w, with the
// arithmetic of weighted_stats.cpp bit for bit (the same sums in the same order), less
// the parts that depend only on x and w, which are done once here: the weight scale,
// the mean and spread of x, its centred and scaled deviations, and their sum of squares.
// tests/planner/test_accessory_lights.cpp holds the searches that use it to the
// reference evaluation, which calls weightedPearson.
class PearsonAgainst {
 public:
  PearsonAgainst(std::vector<double> x, std::vector<double> w) : x_(std::move(x)), w_(std::move(w)) {
    for (const double wi : w_)
      if (!std::isfinite(wi) || wi < 0.0) {
        generic_ = true;  // weightedPearson throws; let it
        return;
      }
    for (const double wi : w_) scale_ = std::max(scale_, wi);
    if (scale_ == 0.0) {
      zero_ = true;
      return;
    }
    double sw = 0.0, swx = 0.0;
    for (std::size_t i = 0; i < x_.size(); ++i) {
      if (w_[i] == 0.0) continue;
      if (!std::isfinite(x_[i])) {
        generic_ = true;
        return;
      }
      const double wi = w_[i] / scale_;
      sw += wi;
      swx += wi * x_[i];
      max_x_ = std::max(max_x_, std::abs(x_[i]));
    }
    if (!(sw > 0.0)) {
      zero_ = true;
      return;
    }
    if (!std::isfinite(swx)) {
      generic_ = true;  // the rescaled fallback of meanOf: rare, leave it to weightedPearson
      return;
    }
    mean_x_ = swx / sw;
    for (std::size_t i = 0; i < x_.size(); ++i)
      if (w_[i] != 0.0) dx_max_ = std::max(dx_max_, std::abs(x_[i] - mean_x_));
    for (std::size_t i = 0; i < x_.size(); ++i) {
      if (w_[i] == 0.0) continue;
      index_.push_back(static_cast<std::uint32_t>(i));
      const double wi = w_[i] / scale_;
      const double dx = (x_[i] - mean_x_) / dx_max_;
      wi_.push_back(wi);
      dx_.push_back(dx);
      wdx_.push_back(wi * dx);
      sxx_ += wi * dx * dx;
    }
  }
  std::size_t size() const { return x_.size(); }
  // y: one value per point (x's order).
  double operator()(const double* y) const {
    if (generic_) return weightedPearson(x_, std::span<const double>(y, x_.size()), w_);
    if (zero_) return 0.0;
    constexpr double eps = std::numeric_limits<double>::epsilon();
    constexpr double kSpreadUlps = 64.0;
    double sw = 0.0, swy = 0.0, max_y = 0.0;
    const std::size_t m = index_.size();
    for (std::size_t j = 0; j < m; ++j) {
      const double yi = y[index_[j]];
      if (!std::isfinite(yi)) return weightedPearson(x_, std::span<const double>(y, x_.size()), w_);
      sw += wi_[j];
      swy += wi_[j] * yi;
      max_y = std::max(max_y, std::abs(yi));
    }
    if (!std::isfinite(swy)) return weightedPearson(x_, std::span<const double>(y, x_.size()), w_);
    const double my = swy / sw;
    double dy_max = 0.0;
    for (std::size_t j = 0; j < m; ++j) dy_max = std::max(dy_max, std::abs(y[index_[j]] - my));
    // correlationOf's spread checks, before the pass that divides by the spread.
    if (dx_max_ <= kSpreadUlps * eps * max_x_ || dy_max <= kSpreadUlps * eps * max_y) return 0.0;
    if (!std::isfinite(dx_max_) || !std::isfinite(dy_max)) return 0.0;
    double syy = 0.0, sxy = 0.0;
    for (std::size_t j = 0; j < m; ++j) {
      const double dy = (y[index_[j]] - my) / dy_max;
      syy += wi_[j] * dy * dy;
      sxy += wdx_[j] * dy;
    }
    return correlationOf(max_y, dy_max, syy, sxy);
  }

  // operator() for kLanes y at once, interleaved (y[i * kLanes + l] is point i of lane l),
  // into out[0, kLanes). Every lane takes operator()'s sums in operator()'s order and
  // arithmetic, so out[l] is operator() of lane l bit for bit; the lanes only run side by
  // side, as independent dependency chains (the sums are serial, and a single one waits
  // on its adder). A lane with a non-finite value is handed to operator() alone.
  static constexpr int kLanes = kIntensityLanes;
  void lanes(const double* y, double* out) const {
    constexpr int L = kLanes;
    auto alone = [&](int l) {
      thread_local std::vector<double> one;
      one.resize(x_.size());
      for (std::size_t i = 0; i < x_.size(); ++i) one[i] = y[i * L + l];
      return (*this)(one.data());
    };
    if (generic_) {
      for (int l = 0; l < L; ++l) out[l] = alone(l);
      return;
    }
    if (zero_) {
      for (int l = 0; l < L; ++l) out[l] = 0.0;
      return;
    }
    double sw = 0.0, swy[L], max_y[L], dy_max[L], syy[L], sxy[L];
    bool finite[L];
    pearsonPassesLanes(y, index_.data(), wi_.data(), wdx_.data(), index_.size(), &sw, swy, max_y, dy_max, syy, sxy,
                       finite);
    for (int l = 0; l < L; ++l)
      out[l] = !finite[l] || !std::isfinite(swy[l]) ? alone(l) : correlationOf(max_y[l], dy_max[l], syy[l], sxy[l]);
  }

 private:
  // The end of operator() from y's largest |y|, spread and sums: 0 where either spread is
  // below rounding or not finite, or a sum of squares is not positive.
  double correlationOf(double max_y, double dy_max, double syy, double sxy) const {
    constexpr double eps = std::numeric_limits<double>::epsilon();
    constexpr double kSpreadUlps = 64.0;
    if (dx_max_ <= kSpreadUlps * eps * max_x_ || dy_max <= kSpreadUlps * eps * max_y) return 0.0;
    if (!std::isfinite(dx_max_) || !std::isfinite(dy_max)) return 0.0;
    if (!(sxx_ > 0.0) || !(syy > 0.0)) return 0.0;
    const double r = sxy / (std::sqrt(sxx_) * std::sqrt(syy));
    if (!std::isfinite(r)) return 0.0;
    return std::clamp(r, -1.0, 1.0);
  }

  std::vector<double> x_, w_;
  bool generic_ = false, zero_ = false;
  double scale_ = 0.0, mean_x_ = 0.0, max_x_ = 0.0, dx_max_ = 0.0, sxx_ = 0.0;
  std::vector<std::uint32_t> index_;  // points with a positive weight
  std::vector<double> wi_, dx_, wdx_;
};

}  // namespace

const char* fillPerceptibilityScopeName(FillPerceptibilityScope scope) {
  return scope == FillPerceptibilityScope::Shadowed ? "shadowed" : "view";
}

FillPerceptibilityScope fillPerceptibilityScopeFromName(const std::string& name) {
  if (name == "view") return FillPerceptibilityScope::View;
  if (name == "shadowed") return FillPerceptibilityScope::Shadowed;
  throw std::invalid_argument("unknown fill perceptibility scope '" + name + "' (view | shadowed)");
}

const char* accessoryStopName(AccessoryStop stop) {
  switch (stop) {
    case AccessoryStop::MaxLights:
      return "max_lights";
    case AccessoryStop::Strength:
      return "strength";
    case AccessoryStop::Gain:
      return "gain";
  }
  return "?";
}

namespace {

// The best intensity of one candidate fill direction (Ill `ill` per element) in the
// current round: state.terms(&ill, I) for every intensity, PearsonAgainst::kLanes
// intensities side by side (lane l is one intensity; a short last group repeats the last
// intensity in its spare lanes, which are not read), each lane's sums in terms()'s order.
// fill_strength: S_fill's Pearson against what every candidate shares.
AccessoryStep bestFillIntensity(const FillState& state, const PearsonAgainst& fill_strength, LonLat dir,
                                const std::vector<float>& ill, const AccessoryOptions& options, double key_intensity) {
  const std::vector<std::size_t>& shadowed = state.shadowed;
  AccessoryStep step{{dir, 0.0, LightRole::Fill}, {0.0, 0.0, -1.0}};
  constexpr int L = PearsonAgainst::kLanes;
  const std::vector<double>& intensities = options.fill_intensities;
  const std::size_t ni = intensities.size();
  thread_local std::vector<double> y;
  y.resize(shadowed.size() * L);
  for (std::size_t g = 0; g < ni; g += L) {
    double I[L], total[L], num[L] = {}, strength_of[L];
    for (int l = 0; l < L; ++l) {
      I[l] = intensities[std::min(g + l, ni - 1)];
      total[l] = kernels::rigIntensity(state.fill_intensity, I[l]);
    }
    // terms()'s after(i): (Ill_key + the fills so far + I Ill_candidate) / total.
    for (std::size_t j = 0; j < shadowed.size(); ++j) {
      const std::size_t i = shadowed[j];
      const double before = state.before(i), c = ill[i];
      for (int l = 0; l < L; ++l) y[j * L + l] = kernels::fillIlluminanceAfter(before, I[l], c, total[l]);
    }
    fill_strength.lanes(y.data(), strength_of);  // Eq. 12
    double den = 0.0;
    for (std::size_t j = 0; j < state.pCount(); ++j) {
      const std::size_t i = state.pElement(j);
      const double before = state.before(i), c = ill[i], v = state.fp.vis[i];
      for (int l = 0; l < L; ++l)
        num[l] += kernels::fillPerceptibilityTerm(v, kernels::fillIlluminanceAfter(before, I[l], c, total[l]));
      den += v;
    }
    for (int l = 0; l < L && g + l < ni; ++l) {
      AccessoryTerms t;
      t.strength = strength_of[l];
      t.perceptibility = kernels::fillPerceptibility(num[l], den);     // Eq. 13
      t.value = kernels::fillObjective(t.strength, t.perceptibility);  // Eq. 11
      if (t.value > step.terms.value) step = {{dir, I[l] * key_intensity, LightRole::Fill}, t};
    }
  }
  return step;
}

// Section 4.2: fill lights one at a time (intensities relative to the key, 1).
FillOutcome planFills(const FillProblem& fp, const ElementIlluminance& source, const SphericalGrid& grid,
                      const AccessoryOptions& options, double key_intensity) {
  FillState state(fp, options);
  // S_fill's Pearson against what every candidate shares: Ill_key and the visibility over
  // Eq. 12's scope (the fast path's; terms() builds the same x and w per call).
  const std::vector<std::size_t>& shadowed = state.shadowed;
  std::vector<double> scope_ill_key(shadowed.size()), scope_vis(shadowed.size());
  for (std::size_t j = 0; j < shadowed.size(); ++j) {
    scope_ill_key[j] = fp.ill_key[shadowed[j]];
    scope_vis[j] = fp.vis[shadowed[j]];
  }
  const PearsonAgainst fill_strength(std::move(scope_ill_key), std::move(scope_vis));

  FillOutcome out;
  out.without = state.terms(nullptr, 0.0);
  const StageRounds rounds = runStageRounds(
      options.max_fill_lights, out.without, options,
      [&](const std::vector<glm::dvec3>& taken) {
        return bestCandidate(grid, taken, [&](int d) {
          const LonLat dir = grid.node(d);
          return bestFillIntensity(state, fill_strength, dir, source(dir), options, key_intensity);
        });
      },
      [&](const AccessoryStep& best) {
        state.add(source(best.light.direction), best.light.intensity / key_intensity);
      });
  finishFillOutcome(rounds, state, out);
  return out;
}

// A candidate detail direction's diffuse ratio per scope element and unit-intensity
// Eq. 16 vector per element (detailCandidateElement), from the eye's part of each
// element's tangent angles (`eyes`, computed once per stage).
struct DetailCandidate {
  std::vector<float> ratio;     // per attached element
  std::vector<glm::dvec2> vec;  // per element, unit intensity
};
DetailCandidate detailCandidate(const DetailState& state, const std::vector<TangentEye>& eyes, const ViewContext& view,
                                LonLat dir, const LocalShapeReading& reading) {
  const DetailProblem& dp = state.dp;
  const std::size_t n = dp.normal.size();
  const glm::dvec3 l = worldFromEye(view.frame, eyeVectorFromLonLat(dir));
  DetailCandidate c{std::vector<float>(state.attached.size()), std::vector<glm::dvec2>(n)};
  std::vector<float> ratio(n);
  for (std::size_t i = 0; i < n; ++i) detailCandidateElement(dp.normal[i], eyes[i], l, reading, &ratio[i], &c.vec[i]);
  for (std::size_t j = 0; j < state.attached.size(); ++j) c.ratio[j] = ratio[state.attached[j]];
  return c;
}

// What the candidates share in one round: ratio_key + the details so far, per attached
// element, the key's plus the details' Eq. 16 vectors, and the rig's intensity with each
// candidate intensity (the reference's sums in the same order).
struct DetailRound {
  std::vector<double> base;
  std::vector<glm::dvec2> base_vec;
  std::vector<double> total;
};
DetailRound detailRound(const DetailState& state, const std::vector<double>& intensities) {
  DetailRound r;
  r.base.resize(state.attached.size());
  for (std::size_t j = 0; j < r.base.size(); ++j) r.base[j] = state.ratioBefore(j);
  r.base_vec.resize(state.dp.normal.size());
  for (std::size_t i = 0; i < r.base_vec.size(); ++i) r.base_vec[i] = state.vectorBefore(i);
  r.total.resize(intensities.size());
  for (std::size_t k = 0; k < r.total.size(); ++k)
    r.total[k] = kernels::rigIntensity(state.detail_intensity, intensities[k]);
  return r;
}

// The best intensity of one candidate detail direction in the current round: the terms of
// every intensity, PearsonAgainst::kLanes intensities side by side (lane l is one
// intensity; a short last group repeats the last intensity in its spare lanes, which are
// not read): P_detail and S_detail with each lane's sums in element order, as the
// reference takes them for that intensity alone.
AccessoryStep bestDetailIntensity(const DetailState& state, const PearsonAgainst& strength, const DetailRound& round,
                                  const DetailCandidate& c, LonLat dir, const AccessoryOptions& options,
                                  double key_intensity) {
  const std::vector<double>& intensities = options.detail_intensities;
  const std::size_t ni = intensities.size(), n = state.dp.normal.size(), na = state.attached.size();
  constexpr int L = PearsonAgainst::kLanes;
  thread_local std::vector<double> y;
  y.resize(na * L);
  const double* pw = state.dp.perceptibility_weight.data();
  // As interleaved (x, y) doubles; data(), not &v[0], which is undefined for an empty
  // vector (no visible sample: n = 0 and nothing is read).
  static_assert(sizeof(glm::dvec2) == 2 * sizeof(double));
  const double* bv = reinterpret_cast<const double*>(round.base_vec.data());
  const double* cv = reinterpret_cast<const double*>(c.vec.data());
  AccessoryStep step{{dir, 0.0, LightRole::Detail}, {0.0, 0.0, -1.0}};
  for (std::size_t g = 0; g < ni; g += L) {
    double I[L], tk[L], p[L], strength_of[L];
    for (int l = 0; l < L; ++l) {
      const std::size_t k = std::min(g + l, ni - 1);
      I[l] = intensities[k], tk[l] = round.total[k];
    }
    detailPerceptibilityLanes(pw, bv, cv, n, I, tk, p);  // Eq. 16 with w_detail
    for (std::size_t j = 0; j < na; ++j)
      for (int l = 0; l < L; ++l)
        y[j * L + l] = kernels::detailRatioAfter(round.base[j], I[l], c.ratio[j], tk[l]);  // ratio_after
    strength.lanes(y.data(), strength_of);                                                 // Eq. 15
    for (int l = 0; l < L && g + l < ni; ++l) {
      AccessoryTerms t;
      t.strength = strength_of[l];
      t.perceptibility = p[l];
      t.value = kernels::detailObjective(t.strength, t.perceptibility);  // Eq. 14
      if (t.value > step.terms.value) step = {{dir, I[l] * key_intensity, LightRole::Detail}, t};
    }
  }
  return step;
}

// The reference's terms without a candidate (the detail lights so far), S_detail by
// PearsonAgainst.
AccessoryTerms detailTermsWithout(const DetailState& state, const PearsonAgainst& strength) {
  AccessoryTerms t;
  const double total = kernels::rigIntensity(state.detail_intensity, 0.0);
  t.strength = strength(state.ratioAfter(nullptr, 0.0, total).data());  // Eq. 15
  t.perceptibility = state.perceptibility(nullptr, 0.0, total);         // Eq. 16
  t.value = kernels::detailObjective(t.strength, t.perceptibility);     // Eq. 14
  return t;
}

// Section 4.3: detail lights one at a time, given the key and the fills. The reference
// search (tests/support/reference_planner.h) with the same arithmetic, organised for
// speed: a candidate direction's ratio and Eq. 16 vector per element do not depend on the
// round, so each is computed once (the first time the round loop needs it) and kept; the
// terms of all the intensities of a candidate are taken in one pass (each sum still in
// element order), and S_detail's Pearson reuses what depends only on the key
// (PearsonAgainst).
std::vector<AccessoryStep> planDetailsFast(const DetailProblem& dp, const ViewContext& view, const SphericalGrid& grid,
                                           const AccessoryOptions& options, double key_intensity,
                                           AccessoryTerms* without) {
  DetailState state(dp, options);
  const PearsonAgainst strength(state.strengthX(), state.strengthWeights());
  // Per element, what tangentAngles() computes from the normal and the eye alone.
  std::vector<TangentEye> eyes(dp.normal.size());
  for (std::size_t i = 0; i < eyes.size(); ++i) eyes[i] = tangentEye(dp.normal[i], dp.to_eye[i]);
  std::vector<std::optional<DetailCandidate>> cache(grid.size());
  auto cached = [&](int d) -> const DetailCandidate& {
    if (!cache[d])
      cache[d] = detailCandidate(state, eyes, view, grid.node(d), options.local);  // one task per d: no race
    return *cache[d];
  };
  *without = detailTermsWithout(state, strength);
  const StageRounds rounds = runStageRounds(
      options.max_detail_lights, *without, options,
      [&](const std::vector<glm::dvec3>& taken) {
        const DetailRound round = detailRound(state, options.detail_intensities);
        return bestCandidate(grid, taken, [&](int d) {
          return bestDetailIntensity(state, strength, round, cached(d), grid.node(d), options, key_intensity);
        });
      },
      [&](const AccessoryStep& best) {
        const int best_index = [&] {
          for (int d = 0; d < grid.size(); ++d)
            if (grid.node(d).lon == best.light.direction.lon && grid.node(d).lat == best.light.direction.lat) return d;
          return -1;
        }();
        const DetailCandidate c = best_index >= 0
                                      ? cached(best_index)
                                      : detailCandidate(state, eyes, view, best.light.direction, options.local);
        // The reference adds I * ratio to every element; only attached ones are ever read.
        state.add(c.ratio.data(), c.vec, best.light.intensity / key_intensity);
      });
  return rounds.placed;
}

float ratioOf(const glm::dvec3& n, const glm::dvec3& l) {
  return glm::dot(n, n) > 0.0 ? static_cast<float>(std::max(0.0, glm::dot(n, l))) : 1.0f;
}

// The simplified fill problem's elements (section 5): the foreground pixels, each with its
// visibility (opacity, into fp->vis) and, per basis, its visibility-weighted Ill.
struct PixelBasis {
  std::array<std::vector<float>, kMaxBasisCount> pixel_ill;  // per basis, every pixel
  std::vector<std::uint32_t> foreground;                     // pixels with a visibility
};
PixelBasis pixelBasis(const ViewContext& view, const BasisIlluminance& basis, FillProblem* fp) {
  const std::size_t pixels = view.samples.pixels.size();
  const int K = basis.count();
  PixelBasis out;
  std::array<std::vector<float>, kMaxBasisCount>& pixel_ill = out.pixel_ill;
  for (int b = 0; b < K; ++b) pixel_ill[b].assign(pixels, 0.0f);
  std::vector<double> pixel_vis(pixels, 0.0);
  tbb::parallel_for(std::size_t{0}, pixels, [&](std::size_t p) {  // each pixel's sums in sample order
    const PixelComposite& px = view.samples.pixels[p];
    double vis = 0.0;
    std::array<double, kMaxBasisCount> sum{};
    for (std::uint32_t k = px.first_sample; k < px.first_sample + px.sample_count; ++k) {
      const float v = view.samples.samples[k].visibility;
      vis += v;
      for (int b = 0; b < K; ++b) sum[b] += static_cast<double>(v) * basis.ill[b][k];
    }
    pixel_vis[p] = vis;
    if (vis <= 0.0) return;
    for (int b = 0; b < K; ++b) pixel_ill[b][p] = static_cast<float>(sum[b] / vis);
  });
  for (std::size_t p = 0; p < pixels; ++p) {
    if (pixel_vis[p] <= 0.0) continue;
    out.foreground.push_back(static_cast<std::uint32_t>(p));
    fp->vis.push_back(static_cast<float>(pixel_vis[p]));
  }
  return out;
}

// The simplified detail problem (section 5): the normal table, bins of the eye-frame
// normal, each with the weights of Eqs. 15 and 16 summed over its samples (Ill_after and
// dL of the sample's pixel; ill_after per foreground pixel), and one element for the
// samples without a normal.
DetailProblem simplifiedDetailProblem(const ViewContext& view, const std::vector<std::uint32_t>& foreground,
                                      const std::vector<double>& ill_after, const glm::dvec3& l, int normal_table_size,
                                      const LocalShapeReading& local) {
  const std::size_t pixels = view.samples.pixels.size();
  const std::size_t n = foreground.size();
  std::vector<double> pixel_after(pixels, 0.0), pixel_luminance(pixels, 0.0);
  for (std::size_t i = 0; i < n; ++i) pixel_after[foreground[i]] = ill_after[i];
  tbb::parallel_for(std::size_t{0}, pixels, [&](std::size_t p) {
    const PixelComposite& px = view.samples.pixels[p];
    for (std::uint32_t k = px.first_sample; k < px.first_sample + px.sample_count; ++k) {
      const ViewSample& s = view.samples.samples[k];
      pixel_luminance[p] += s.visibility * pixel_after[p] * ratioOf(glm::dvec3(s.normal), l);
    }
  });
  const int S = normal_table_size;
  // Each sample's bin (in parallel: a function of the sample alone); the sums below run
  // serially in scan order.
  std::vector<int> sample_bin(view.samples.samples.size(), -1);
  tbb::parallel_for(std::size_t{0}, sample_bin.size(), [&](std::size_t k) {
    const ViewSample& s = view.samples.samples[k];
    if (glm::dot(s.normal, s.normal) == 0.0f) return;
    const glm::dvec3 ne = eyeFromWorld(view.frame, glm::dvec3(s.normal));
    const double theta = std::acos(std::clamp(ne.z, -1.0, 1.0)), phi = std::atan2(ne.y, ne.x);
    const int it = std::min(S - 1, static_cast<int>(theta / std::numbers::pi * S));
    const int ip = std::min(S - 1, static_cast<int>((phi + std::numbers::pi) / (2.0 * std::numbers::pi) * S));
    sample_bin[k] = it * S + ip;
  });
  std::vector<double> ws(static_cast<std::size_t>(S) * S, 0.0), wp(ws.size(), 0.0);
  std::vector<glm::dvec3> nsum(ws.size(), glm::dvec3(0.0));
  double unshaded_strength = 0.0, unshaded_percept = 0.0;  // samples without a normal
  for (std::size_t p = 0; p < pixels; ++p) {
    const PixelComposite& px = view.samples.pixels[p];
    const double ill = pixel_after[p];
    const double dill = justNoticeableDifference(perceivedLuminance8(ill));
    const double dl = justNoticeableDifference(perceivedLuminance8(pixel_luminance[p]));
    for (std::uint32_t k = px.first_sample; k < px.first_sample + px.sample_count; ++k) {
      const ViewSample& s = view.samples.samples[k];
      if (sample_bin[k] < 0) {
        unshaded_strength += s.visibility * ill / dill;
        unshaded_percept += s.visibility * ill / dl;
        continue;
      }
      const std::size_t b = static_cast<std::size_t>(sample_bin[k]);
      ws[b] += s.visibility * ill / dill;
      wp[b] += s.visibility * ill / dl;
      nsum[b] += static_cast<double>(s.visibility) * glm::dvec3(s.normal);
    }
  }
  DetailProblem dp;
  for (std::size_t b = 0; b < ws.size(); ++b) {
    if (glm::length(nsum[b]) == 0.0) continue;
    const glm::dvec3 normal = glm::normalize(nsum[b]);
    dp.strength_weight.push_back(ws[b]);
    dp.perceptibility_weight.push_back(wp[b]);
    dp.normal.push_back(normal);
    dp.to_eye.push_back(view.frame.back);  // the eye ray as the view axis
    dp.ratio_key.push_back(ratioOf(normal, l));
    dp.detail_key.push_back(detailVector(tangentAngles(normal, l, view.frame.back), 1.0, local));
  }
  if (unshaded_strength > 0.0) {  // homogeneous material: ratio 1 for every light, no w_detail
    dp.strength_weight.push_back(unshaded_strength);
    dp.perceptibility_weight.push_back(unshaded_percept);
    dp.normal.push_back(glm::dvec3(0.0));
    dp.to_eye.push_back(view.frame.back);
    dp.ratio_key.push_back(1.0f);
    dp.detail_key.push_back(glm::dvec2(0.0));
  }
  return dp;
}

}  // namespace

StageSearches accessory::fastStageSearches() { return {planFills, planDetailsFast}; }

AccessoryResult planAccessoryLights(const ViewContext& view, const Light& key, std::span<const float> key_ill,
                                    const IlluminanceSource& illuminance, const SphericalGrid& grid,
                                    const AccessoryOptions& options) {
  return planAccessoryLightsWith(fastStageSearches(), view, key, key_ill, illuminance, grid, options);
}

AccessoryResult planAccessoryLightsSimplified(const ViewContext& view, const BasisIlluminance& basis, const Light& key,
                                              const SphericalGrid& grid, const AccessoryOptions& options,
                                              int normal_table_size) {
  return planAccessoryLightsSimplifiedWith(fastStageSearches(), view, basis, key, grid, options, normal_table_size);
}

namespace {

// The fill stage's outcome and time into the result.
void storeFillOutcome(const accessory::FillOutcome& fills, std::chrono::steady_clock::time_point t0,
                      AccessoryResult& result) {
  result.fills = fills.fills;
  result.fill_without = fills.without;
  result.fill_stop = fills.stop;
  result.fill_rejected = fills.rejected;
  result.fill_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

AccessoryResult accessory::planAccessoryLightsWith(const StageSearches& searches, const ViewContext& view,
                                                   const Light& key, std::span<const float> key_ill,
                                                   const IlluminanceSource& illuminance, const SphericalGrid& grid,
                                                   const AccessoryOptions& options) {
  using Clock = std::chrono::steady_clock;
  AccessoryResult result;
  const double key_intensity = key.intensity > 0.0 ? key.intensity : 1.0;
  const glm::dvec3 l = worldFromEye(view.frame, eyeVectorFromLonLat(key.direction));
  // The samples that matter, pixel by pixel.
  std::vector<std::uint32_t> index, pixel_of;
  for (std::size_t p = 0; p < view.samples.pixels.size(); ++p) {
    const PixelComposite& px = view.samples.pixels[p];
    for (std::uint32_t k = px.first_sample; k < px.first_sample + px.sample_count; ++k)
      if (view.samples.samples[k].visibility >= 1e-4f)
        index.push_back(k), pixel_of.push_back(static_cast<std::uint32_t>(p));
  }
  const std::size_t n = index.size();

  const auto t0 = Clock::now();
  FillProblem fp{std::vector<float>(n), std::vector<float>(n)};
  for (std::size_t i = 0; i < n; ++i) {
    fp.vis[i] = view.samples.samples[index[i]].visibility;
    fp.ill_key[i] = key_ill[index[i]];
  }
  const FillOutcome fills = searches.fills(
      fp,
      [&](LonLat d) {
        const std::vector<float> full = illuminance(d);
        std::vector<float> out(n);
        for (std::size_t i = 0; i < n; ++i) out[i] = full[index[i]];
        return out;
      },
      grid, options, key_intensity);
  storeFillOutcome(fills, t0, result);

  const auto t1 = Clock::now();
  DetailProblem dp;
  // dL per pixel from the key and fill lighting (Eq. 1 composite; reading 1).
  std::vector<double> pixel_luminance(view.samples.pixels.size(), 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const ViewSample& s = view.samples.samples[index[i]];
    pixel_luminance[pixel_of[i]] += s.visibility * fills.ill_after[i] * ratioOf(glm::dvec3(s.normal), l);
  }
  for (std::size_t i = 0; i < n; ++i) {
    const ViewSample& s = view.samples.samples[index[i]];
    const glm::dvec3 normal(s.normal);
    const glm::dvec3 v = glm::normalize(view.camera.position - glm::dvec3(s.position));
    const double ill = fills.ill_after[i];
    dp.strength_weight.push_back(s.visibility * ill / justNoticeableDifference(perceivedLuminance8(ill)));
    dp.perceptibility_weight.push_back(s.visibility * ill /
                                       justNoticeableDifference(perceivedLuminance8(pixel_luminance[pixel_of[i]])));
    dp.normal.push_back(normal);
    dp.to_eye.push_back(v);
    dp.ratio_key.push_back(ratioOf(normal, l));
    dp.detail_key.push_back(glm::dot(normal, normal) > 0.0
                                ? detailVector(tangentAngles(normal, l, v), 1.0, options.local)
                                : glm::dvec2(0.0));
  }
  result.details = searches.details(dp, view, grid, options, key_intensity, &result.detail_without);
  result.detail_seconds = std::chrono::duration<double>(Clock::now() - t1).count();
  return result;
}

AccessoryResult accessory::planAccessoryLightsSimplifiedWith(const StageSearches& searches, const ViewContext& view,
                                                             const BasisIlluminance& basis, const Light& key,
                                                             const SphericalGrid& grid, const AccessoryOptions& options,
                                                             int normal_table_size) {
  using Clock = std::chrono::steady_clock;
  AccessoryResult result;
  const double key_intensity = key.intensity > 0.0 ? key.intensity : 1.0;
  const glm::dvec3 l = worldFromEye(view.frame, eyeVectorFromLonLat(key.direction));

  // Per pixel and basis: visibility-weighted Ill; per pixel: its visibility (opacity).
  const auto t0 = Clock::now();
  const int K = basis.count();
  FillProblem fp;
  const PixelBasis pb = pixelBasis(view, basis, &fp);
  const std::vector<std::uint32_t>& foreground = pb.foreground;
  const std::size_t n = foreground.size();
  auto interpolate = [&](LonLat d) {
    const BasisWeights beta = basisWeights(d, basis.layout);
    std::vector<float> out(n, 0.0f);
    for (int b = 0; b < K; ++b) {
      if (beta.w[b] == 0.0f) continue;
      for (std::size_t i = 0; i < n; ++i) out[i] += beta.w[b] * pb.pixel_ill[b][foreground[i]];
    }
    return out;
  };
  fp.ill_key = interpolate(key.direction);
  const FillOutcome fills = searches.fills(fp, interpolate, grid, options, key_intensity);
  storeFillOutcome(fills, t0, result);

  // The normal table: bins of the eye-frame normal, each with the weights of Eqs. 15 and
  // 16 summed over its samples (Ill_after and dL of the sample's pixel).
  const auto t1 = Clock::now();
  const DetailProblem dp =
      simplifiedDetailProblem(view, foreground, fills.ill_after, l, normal_table_size, options.local);
  result.details = searches.details(dp, view, grid, options, key_intensity, &result.detail_without);
  result.detail_seconds = std::chrono::duration<double>(Clock::now() - t1).count();
  return result;
}

}  // namespace keylight
