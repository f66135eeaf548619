#include <keylight/planner/accessory_lights.h>
#include <keylight/planner/perception.h>
#include <keylight/planner/weighted_stats.h>

#include <tbb/parallel_for.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <span>

namespace keylight {
namespace {

// The fill problem over some elements (samples or pixels): each with its visibility and
// the key light's Ill. A candidate gives one Ill per element.
struct FillProblem {
  std::vector<float> vis, ill_key;
};
using ElementIlluminance = std::function<std::vector<float>(LonLat)>;

// The detail problem over some elements (samples or normal-table bins): the weight of
// Eq. 15 (vis Ill / dIll), the weight of Eq. 16 (vis Ill / dL), the normal, the vector
// toward the eye, and the key light's ratio and Eq. 16 vector.
struct DetailProblem {
  std::vector<double> strength_weight, perceptibility_weight;
  std::vector<glm::dvec3> normal, to_eye;
  std::vector<float> ratio_key;
  std::vector<glm::dvec2> detail_key;
};

// Perceptibility of one element's illuminance (Eq. 13's contrast_ill / dIll): Ill in
// 8-bit units over its just-noticeable difference (Eq. 2 with Ill for L), which grows with
// Ill and saturates where the 8-bit range does.
// x8 / dL(x8) = x8^(3/8) / 10, tabulated over x8 in [1, 256] (the hot loop of the fill
// search evaluates it per element and candidate; linear interpolation between 2048
// entries is within 4e-4 relative of x^(3/8) / 10 just above the 8-bit floor x8 = 1,
// where the curve bends most, 1.1e-4 above x8 = 2 and 5e-6 above x8 = 10).
double illuminancePerceptibility(double ill) {
  static const std::vector<double> table = [] {
    std::vector<double> t(2049);
    for (std::size_t i = 0; i < t.size(); ++i) {
      const double x = 1.0 + 255.0 * static_cast<double>(i) / 2048.0;
      t[i] = x / justNoticeableDifference(x);
    }
    return t;
  }();
  const double u = (perceivedLuminance8(ill) - 1.0) / 255.0 * 2048.0;
  const std::size_t i = std::min<std::size_t>(static_cast<std::size_t>(u), 2047);
  const double f = u - static_cast<double>(i);
  return table[i] + (table[i + 1] - table[i]) * f;
}


// The lane loops of the accessory searches (four intensities side by side, lane l one
// intensity, see PearsonAgainst::lanes), compiled for AVX-512, AVX2 and the x86-64
// baseline: each lane's arithmetic is the scalar code's (IEEE add, multiply, divide,
// square root; this file is built with -ffp-contract=off, so no clone fuses a multiply-add),
// so every clone gives the same values; the wider ones take more lanes per instruction.
constexpr int kIntensityLanes = 4;
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define KEYLIGHT_LANE_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define KEYLIGHT_LANE_CLONES
#endif

// P_detail (Eq. 16 with w_detail) of each lane: sum_i pw_i |base_i + I_l vec_i| / total_l,
// in element order (base and vec: n interleaved (x, y) pairs).
KEYLIGHT_LANE_CLONES void detailPerceptibilityLanes(const double* pw, const double* base, const double* vec,
                                                    std::size_t n, const double* intensity, const double* total,
                                                    double* p) {
  constexpr int L = kIntensityLanes;
  double sum[L] = {};
  for (std::size_t i = 0; i < n; ++i) {
    const double bx = base[2 * i], by = base[2 * i + 1], cx = vec[2 * i], cy = vec[2 * i + 1], w = pw[i];
    for (int l = 0; l < L; ++l) {
      const double vx = bx + intensity[l] * cx, vy = by + intensity[l] * cy;
      sum[l] += w * std::sqrt(vx * vx + vy * vy) / total[l];  // glm::length(base + I vec)
    }
  }
  for (int l = 0; l < L; ++l) p[l] = sum[l];
}

// The three passes of PearsonAgainst::operator() for each lane (y interleaved, read at
// index[j] for j < m, with the weights wi and wi dx): the sums of wi and wi y, the
// largest |y|, then the spread about the mean, then the sums of squares and products.
KEYLIGHT_LANE_CLONES void pearsonPassesLanes(const double* y, const std::uint32_t* index, const double* wi,
                                             const double* wdx, std::size_t m, double* sw_out, double* swy,
                                             double* max_y, double* dy_max, double* syy, double* sxy,
                                             bool* finite) {
  constexpr int L = kIntensityLanes;
  double sw = 0.0, s1[L] = {}, mx[L] = {}, my[L], dm[L] = {}, s2[L] = {}, s3[L] = {};
  bool ok[L];
  for (int l = 0; l < L; ++l) ok[l] = true;
  for (std::size_t j = 0; j < m; ++j) {
    const double* yj = y + static_cast<std::size_t>(index[j]) * L;
    sw += wi[j];
    for (int l = 0; l < L; ++l) {
      const double yi = yj[l], ay = std::abs(yi);
      ok[l] = ok[l] && std::isfinite(yi);
      s1[l] += wi[j] * yi;
      mx[l] = mx[l] < ay ? ay : mx[l];  // std::max(max_y, |y|)
    }
  }
  for (int l = 0; l < L; ++l) my[l] = s1[l] / sw;
  for (std::size_t j = 0; j < m; ++j) {
    const double* yj = y + static_cast<std::size_t>(index[j]) * L;
    for (int l = 0; l < L; ++l) {
      const double d = std::abs(yj[l] - my[l]);
      dm[l] = dm[l] < d ? d : dm[l];  // std::max(dy_max, |y - mean|)
    }
  }
  for (std::size_t j = 0; j < m; ++j) {
    const double* yj = y + static_cast<std::size_t>(index[j]) * L;
    for (int l = 0; l < L; ++l) {
      const double dy = (yj[l] - my[l]) / dm[l];
      s2[l] += wi[j] * dy * dy;
      s3[l] += wdx[j] * dy;
    }
  }
  *sw_out = sw;
  for (int l = 0; l < L; ++l) {
    swy[l] = s1[l], max_y[l] = mx[l], dy_max[l] = dm[l], syy[l] = s2[l], sxy[l] = s3[l];
    finite[l] = ok[l];
  }
}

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

// Whether grid node i points where one of the lights already placed in this stage points
// (eye vectors; the latitude-0 row is one direction, the headlight). Such a candidate is
// not a new light but more intensity for an old one, which would let a stage stack lights
// beyond its intensity set (three 0.5 fills at the headlight make one of 1.5), so the
// search leaves it out.
bool alreadyTaken(const SphericalGrid& grid, int i, const std::vector<glm::dvec3>& taken) {
  const glm::dvec3 e = grid.eyeVector(i);
  for (const glm::dvec3& t : taken)
    if (glm::dot(e, t) > 1.0 - 1e-12) return true;
  return false;
}

template <class Evaluate>
AccessoryStep bestCandidate(const SphericalGrid& grid, const std::vector<glm::dvec3>& taken, const Evaluate& evaluate) {
  // Per direction the best intensity; then the first best direction in grid order, so the
  // choice does not depend on the thread count.
  std::vector<AccessoryStep> per_direction(grid.size());
  std::vector<char> skip(grid.size(), 0);
  for (int i = 0; i < grid.size(); ++i) skip[i] = alreadyTaken(grid, i, taken);
  tbb::parallel_for(0, grid.size(), [&](int i) {
    if (!skip[i]) per_direction[i] = evaluate(i);
  });
  AccessoryStep best{{}, {0.0, 0.0, -1.0}};
  bool found = false;
  for (int i = 0; i < grid.size(); ++i)
    if (!skip[i] && (!found || per_direction[i].terms.value > best.terms.value)) {
      best = per_direction[i];
      found = true;
    }
  return best;
}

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
    case AccessoryStop::MaxLights: return "max_lights";
    case AccessoryStop::Strength: return "strength";
    case AccessoryStop::Gain: return "gain";
  }
  return "?";
}

namespace {

bool worthAdding(const AccessoryTerms& before, const AccessoryTerms& after, const AccessoryOptions& o) {
  if (after.strength < o.min_strength) return false;
  if (before.value <= 0.0) return after.value > 0.0;
  return (after.value - before.value) / before.value >= o.min_gain;
}

struct FillOutcome {
  std::vector<AccessoryStep> fills;
  AccessoryTerms without;
  AccessoryStop stop = AccessoryStop::MaxLights;
  AccessoryStep rejected{{}, {0.0, 0.0, -1.0}};
  std::vector<double> ill_after;  // per element, after the fills (normalised)
};

// Section 4.2: fill lights one at a time (intensities relative to the key, 1).
FillOutcome planFills(const FillProblem& fp, const ElementIlluminance& source, const SphericalGrid& grid,
                      const AccessoryOptions& options, double key_intensity) {
  const std::size_t n = fp.vis.size();
  std::vector<double> fill_sum(n, 0.0);  // sum_f I_f Ill_f
  double fill_intensity = 0.0;
  std::vector<std::size_t> shadowed;  // Eq. 12's scope: Ill_key below the threshold
  for (std::size_t i = 0; i < n; ++i)
    if (fp.ill_key[i] < options.shadow_threshold) shadowed.push_back(i);

  // Eq. 13's elements: every one, or Eq. 12's scope (FillPerceptibilityScope).
  const bool p_over_scope = options.fill_perceptibility_scope == FillPerceptibilityScope::Shadowed;
  const std::size_t p_count = p_over_scope ? shadowed.size() : n;
  auto p_element = [&](std::size_t j) { return p_over_scope ? shadowed[j] : j; };

  auto terms = [&](const std::vector<float>* candidate, double intensity) {
    AccessoryTerms t;
    const double total = 1.0 + fill_intensity + intensity;
    auto after = [&](std::size_t i) {
      return (fp.ill_key[i] + fill_sum[i] + (candidate ? intensity * (*candidate)[i] : 0.0)) / total;
    };
    std::vector<double> x(shadowed.size()), y(shadowed.size()), w(shadowed.size());
    for (std::size_t j = 0; j < shadowed.size(); ++j) {
      x[j] = fp.ill_key[shadowed[j]];
      y[j] = after(shadowed[j]);
      w[j] = fp.vis[shadowed[j]];
    }
    t.strength = weightedPearson(x, y, w);  // Eq. 12
    // Perceptibility in the image as rendered: the normalised Ill_after (the renderer
    // divides by the total intensity), so a fill that repeats the key changes nothing and
    // a fill never lowers P where its Ill is at least the key's.
    double num = 0.0, den = 0.0;
    for (std::size_t j = 0; j < p_count; ++j) {
      const std::size_t i = p_element(j);
      num += fp.vis[i] * illuminancePerceptibility(after(i));
      den += fp.vis[i];
    }
    t.perceptibility = den > 0.0 ? num / den : 0.0;  // Eq. 13
    t.value = t.strength * t.perceptibility;         // Eq. 11
    return t;
  };

  // S_fill's Pearson against what every candidate shares: Ill_key and the visibility over
  // Eq. 12's scope (the fast path's; terms() builds the same x and w per call).
  std::vector<double> scope_ill_key(shadowed.size()), scope_vis(shadowed.size());
  for (std::size_t j = 0; j < shadowed.size(); ++j) {
    scope_ill_key[j] = fp.ill_key[shadowed[j]];
    scope_vis[j] = fp.vis[shadowed[j]];
  }
  const PearsonAgainst fill_strength(std::move(scope_ill_key), std::move(scope_vis));

  FillOutcome out;
  out.without = terms(nullptr, 0.0);
  AccessoryTerms current = out.without;
  std::vector<glm::dvec3> taken;  // eye vectors of the fills so far
  for (int added = 0; added < options.max_fill_lights; ++added) {
    const AccessoryStep best = bestCandidate(grid, taken, [&](int d) {
      const LonLat dir = grid.node(d);
      const std::vector<float> ill = source(dir);
      AccessoryStep step{{dir, 0.0, LightRole::Fill}, {0.0, 0.0, -1.0}};
      if (options.reference_evaluation) {
        for (double I : options.fill_intensities) {
          const AccessoryTerms t = terms(&ill, I);
          if (t.value > step.terms.value) step = {{dir, I * key_intensity, LightRole::Fill}, t};
        }
        return step;
      }
      // terms(&ill, I) for every intensity, PearsonAgainst::kLanes intensities side by
      // side (lane l is one intensity; a short last group repeats the last intensity in
      // its spare lanes, which are not read), each lane's sums in terms()'s order.
      constexpr int L = PearsonAgainst::kLanes;
      const std::vector<double>& intensities = options.fill_intensities;
      const std::size_t ni = intensities.size();
      thread_local std::vector<double> y;
      y.resize(shadowed.size() * L);
      for (std::size_t g = 0; g < ni; g += L) {
        double I[L], total[L], num[L] = {}, strength_of[L];
        for (int l = 0; l < L; ++l) {
          I[l] = intensities[std::min(g + l, ni - 1)];
          total[l] = 1.0 + fill_intensity + I[l];
        }
        // terms()'s after(i): (Ill_key + the fills so far + I Ill_candidate) / total.
        for (std::size_t j = 0; j < shadowed.size(); ++j) {
          const std::size_t i = shadowed[j];
          const double before = fp.ill_key[i] + fill_sum[i], c = ill[i];
          for (int l = 0; l < L; ++l) y[j * L + l] = (before + I[l] * c) / total[l];
        }
        fill_strength.lanes(y.data(), strength_of);  // Eq. 12
        double den = 0.0;
        for (std::size_t j = 0; j < p_count; ++j) {
          const std::size_t i = p_element(j);
          const double before = fp.ill_key[i] + fill_sum[i], c = ill[i], v = fp.vis[i];
          for (int l = 0; l < L; ++l) num[l] += v * illuminancePerceptibility((before + I[l] * c) / total[l]);
          den += v;
        }
        for (int l = 0; l < L && g + l < ni; ++l) {
          AccessoryTerms t;
          t.strength = strength_of[l];
          t.perceptibility = den > 0.0 ? num[l] / den : 0.0;  // Eq. 13
          t.value = t.strength * t.perceptibility;            // Eq. 11
          if (t.value > step.terms.value) step = {{dir, I[l] * key_intensity, LightRole::Fill}, t};
        }
      }
      return step;
    });
    if (!worthAdding(current, best.terms, options)) {
      out.stop = best.terms.strength < options.min_strength ? AccessoryStop::Strength : AccessoryStop::Gain;
      out.rejected = best;
      break;
    }
    const std::vector<float> ill = source(best.light.direction);
    const double I = best.light.intensity / key_intensity;
    for (std::size_t i = 0; i < n; ++i) fill_sum[i] += I * ill[i];
    fill_intensity += I;
    out.fills.push_back(best);
    taken.push_back(eyeVectorFromLonLat(best.light.direction));
    current = best.terms;
  }
  out.ill_after.resize(n);
  for (std::size_t i = 0; i < n; ++i) out.ill_after[i] = (fp.ill_key[i] + fill_sum[i]) / (1.0 + fill_intensity);
  return out;
}

// Section 4.3: detail lights one at a time, given the key and the fills (the reference
// evaluation).
std::vector<AccessoryStep> planDetailsReference(const DetailProblem& dp, const ViewContext& view, const SphericalGrid& grid,
                                       const AccessoryOptions& options, double key_intensity, AccessoryTerms* without) {
  const std::size_t n = dp.normal.size();
  std::vector<double> detail_sum(n, 0.0);  // sum_d I_d ratio_d
  std::vector<glm::dvec2> detail_vec(n, glm::dvec2(0.0));
  double detail_intensity = 0.0;
  std::vector<std::size_t> attached;  // Eq. 15's scope: ratio_key below the threshold
  for (std::size_t i = 0; i < n; ++i)
    if (dp.ratio_key[i] < options.ratio_threshold) attached.push_back(i);

  struct Candidate {
    std::vector<float> ratio;
    std::vector<glm::dvec2> vec;  // unit intensity
  };
  auto candidate = [&](LonLat dir) {
    const glm::dvec3 l = worldFromEye(view.frame, eyeVectorFromLonLat(dir));
    Candidate c{std::vector<float>(n), std::vector<glm::dvec2>(n)};
    for (std::size_t i = 0; i < n; ++i) {
      if (glm::dot(dp.normal[i], dp.normal[i]) == 0.0) {
        c.ratio[i] = 1.0f;
        c.vec[i] = glm::dvec2(0.0);
        continue;
      }
      c.ratio[i] = static_cast<float>(std::max(0.0, glm::dot(dp.normal[i], l)));
      c.vec[i] = detailVector(tangentAngles(dp.normal[i], l, dp.to_eye[i]), 1.0, options.local);
    }
    return c;
  };
  auto terms = [&](const Candidate* c, double intensity) {
    AccessoryTerms t;
    const double total = 1.0 + detail_intensity + intensity;
    std::vector<double> x(attached.size()), y(attached.size()), w(attached.size());
    for (std::size_t j = 0; j < attached.size(); ++j) {
      const std::size_t i = attached[j];
      x[j] = dp.ratio_key[i];
      y[j] = (dp.ratio_key[i] + detail_sum[i] + (c ? intensity * c->ratio[i] : 0.0)) / total;  // ratio_after
      w[j] = dp.strength_weight[i];
    }
    t.strength = weightedPearson(x, y, w);  // Eq. 15
    double p = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const glm::dvec2 v = dp.detail_key[i] + detail_vec[i] + (c ? intensity * c->vec[i] : glm::dvec2(0.0));
      p += dp.perceptibility_weight[i] * glm::length(v) / total;  // Eq. 16 with w_detail
    }
    t.perceptibility = p;
    t.value = t.strength * t.perceptibility;  // Eq. 14
    return t;
  };

  std::vector<AccessoryStep> details;
  *without = terms(nullptr, 0.0);
  AccessoryTerms current = *without;
  std::vector<glm::dvec3> taken;  // eye vectors of the details so far
  for (int added = 0; added < options.max_detail_lights; ++added) {
    const AccessoryStep best = bestCandidate(grid, taken, [&](int d) {
      const LonLat dir = grid.node(d);
      const Candidate c = candidate(dir);
      AccessoryStep step{{dir, 0.0, LightRole::Detail}, {0.0, 0.0, -1.0}};
      for (double I : options.detail_intensities) {
        const AccessoryTerms t = terms(&c, I);
        if (t.value > step.terms.value) step = {{dir, I * key_intensity, LightRole::Detail}, t};
      }
      return step;
    });
    if (!worthAdding(current, best.terms, options)) break;
    const Candidate c = candidate(best.light.direction);
    const double I = best.light.intensity / key_intensity;
    for (std::size_t i = 0; i < n; ++i) {
      detail_sum[i] += I * c.ratio[i];
      detail_vec[i] += I * c.vec[i];
    }
    detail_intensity += I;
    details.push_back(best);
    taken.push_back(eyeVectorFromLonLat(best.light.direction));
    current = best.terms;
  }
  return details;
}

// planDetailsReference with the same arithmetic, organised for speed: a candidate
// direction's ratio and Eq. 16 vector per element do not depend on the round, so each is
// computed once (the first time the round loop needs it) and kept; the terms of all the
// intensities of a candidate are taken in one pass (each sum still in element order), and
// S_detail's Pearson reuses what depends only on the key (PearsonAgainst).
std::vector<AccessoryStep> planDetailsFast(const DetailProblem& dp, const ViewContext& view, const SphericalGrid& grid,
                                           const AccessoryOptions& options, double key_intensity,
                                           AccessoryTerms* without) {
  const std::size_t n = dp.normal.size();
  std::vector<double> detail_sum(n, 0.0);  // sum_d I_d ratio_d
  std::vector<glm::dvec2> detail_vec(n, glm::dvec2(0.0));
  double detail_intensity = 0.0;
  std::vector<std::size_t> attached;  // Eq. 15's scope: ratio_key below the threshold
  for (std::size_t i = 0; i < n; ++i)
    if (dp.ratio_key[i] < options.ratio_threshold) attached.push_back(i);
  const std::size_t na = attached.size();
  std::vector<double> x(na), w(na);
  for (std::size_t j = 0; j < na; ++j) {
    x[j] = dp.ratio_key[attached[j]];
    w[j] = dp.strength_weight[attached[j]];
  }
  const PearsonAgainst strength(x, w);

  // Per element, what tangentAngles() computes from the normal and the eye alone.
  struct Element {
    double cos_vn;
    glm::dvec3 eu;     // the eye ray projected on the tangent plane, normalised
    bool degenerate;   // eye along the normal (or no normal)
  };
  std::vector<Element> element(n);
  for (std::size_t i = 0; i < n; ++i) {
    const glm::dvec3& nn = dp.normal[i];
    const glm::dvec3& v = dp.to_eye[i];
    Element& e = element[i];
    e.cos_vn = std::abs(glm::dot(nn, v));
    const glm::dvec3 es = v - glm::dot(nn, v) * nn;
    const double le = glm::length(es);
    e.degenerate = le < 1e-12;
    e.eu = e.degenerate ? glm::dvec3(0.0) : es / le;
  }
  struct Candidate {
    std::vector<float> ratio;      // per attached element
    std::vector<glm::dvec2> vec;   // per element, unit intensity
  };
  auto candidate = [&](LonLat dir) {
    const glm::dvec3 l = worldFromEye(view.frame, eyeVectorFromLonLat(dir));
    Candidate c{std::vector<float>(na), std::vector<glm::dvec2>(n)};
    std::vector<float> ratio(n);
    for (std::size_t i = 0; i < n; ++i) {
      const glm::dvec3& nn = dp.normal[i];
      if (glm::dot(nn, nn) == 0.0) {
        ratio[i] = 1.0f;
        c.vec[i] = glm::dvec2(0.0);
        continue;
      }
      ratio[i] = static_cast<float>(std::max(0.0, glm::dot(nn, l)));
      // detailVector's attached-shadow gate first: its vector is 0 whatever the angles.
      if (options.local.gate_attached_shadow && glm::dot(nn, l) <= 0.0) {
        c.vec[i] = glm::dvec2(0.0);
        continue;
      }
      // tangentAngles(nn, l, to_eye) with the eye's part from `element`.
      const Element& e = element[i];
      TangentAngles a{};
      a.cos_ln = glm::dot(nn, l);
      a.sin_ln = std::sqrt(std::max(0.0, 1.0 - a.cos_ln * a.cos_ln));
      a.cos_vn = e.cos_vn;
      const glm::dvec3 ls = l - a.cos_ln * nn;
      const double ll = glm::length(ls);
      if (ll < 1e-12 || e.degenerate) {
        a.sin_theta = 0.0;
        a.cos_theta = 1.0;
      } else {
        const glm::dvec3 lu = ls / ll;
        a.cos_theta = std::clamp(glm::dot(lu, e.eu), -1.0, 1.0);
        a.sin_theta = glm::length(glm::cross(e.eu, lu));
      }
      c.vec[i] = detailVector(a, 1.0, options.local);
    }
    for (std::size_t j = 0; j < na; ++j) c.ratio[j] = ratio[attached[j]];
    return c;
  };
  std::vector<std::optional<Candidate>> cache(grid.size());
  auto cached = [&](int d) -> const Candidate& {
    if (!cache[d]) cache[d] = candidate(grid.node(d));  // one task per d: no race
    return *cache[d];
  };
  const std::vector<double>& intensities = options.detail_intensities;
  const std::size_t ni = intensities.size();

  // The reference's terms() without a candidate (the detail lights so far).
  auto termsWithout = [&]() {
    AccessoryTerms t;
    const double total = 1.0 + detail_intensity;
    std::vector<double> y(na);
    for (std::size_t j = 0; j < na; ++j) {
      const std::size_t i = attached[j];
      y[j] = (dp.ratio_key[i] + detail_sum[i] + 0.0) / total;
    }
    t.strength = strength(y.data());
    double p = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const glm::dvec2 v = dp.detail_key[i] + detail_vec[i] + glm::dvec2(0.0);
      p += dp.perceptibility_weight[i] * glm::length(v) / total;
    }
    t.perceptibility = p;
    t.value = t.strength * t.perceptibility;
    return t;
  };

  std::vector<AccessoryStep> details;
  *without = termsWithout();
  AccessoryTerms current = *without;
  std::vector<glm::dvec3> taken;  // eye vectors of the details so far
  for (int added = 0; added < options.max_detail_lights; ++added) {
    // What the candidates share this round: ratio_key + the details so far, per attached
    // element, and the key's plus the details' Eq. 16 vectors (the reference's sums in
    // the same order).
    std::vector<double> base(na);
    for (std::size_t j = 0; j < na; ++j) base[j] = dp.ratio_key[attached[j]] + detail_sum[attached[j]];
    std::vector<glm::dvec2> base_vec(n);
    for (std::size_t i = 0; i < n; ++i) base_vec[i] = dp.detail_key[i] + detail_vec[i];
    std::vector<double> total(ni);
    for (std::size_t k = 0; k < ni; ++k) total[k] = 1.0 + detail_intensity + intensities[k];
    const AccessoryStep best = bestCandidate(grid, taken, [&](int d) {
      const LonLat dir = grid.node(d);
      const Candidate& c = cached(d);
      // The terms of every intensity, PearsonAgainst::kLanes intensities side by side
      // (lane l is one intensity; a short last group repeats the last intensity in its
      // spare lanes, which are not read): P_detail and S_detail with each lane's sums in
      // element order, as the reference takes them for that intensity alone.
      constexpr int L = PearsonAgainst::kLanes;
      thread_local std::vector<double> y;
      y.resize(na * L);
      const double* pw = dp.perceptibility_weight.data();
      const double* bv = &base_vec[0].x;
      const double* cv = &c.vec[0].x;
      AccessoryStep step{{dir, 0.0, LightRole::Detail}, {0.0, 0.0, -1.0}};
      for (std::size_t g = 0; g < ni; g += L) {
        double I[L], tk[L], p[L], strength_of[L];
        for (int l = 0; l < L; ++l) {
          const std::size_t k = std::min(g + l, ni - 1);
          I[l] = intensities[k], tk[l] = total[k];
        }
        detailPerceptibilityLanes(pw, bv, cv, n, I, tk, p);  // Eq. 16 with w_detail
        for (std::size_t j = 0; j < na; ++j)
          for (int l = 0; l < L; ++l) y[j * L + l] = (base[j] + I[l] * c.ratio[j]) / tk[l];  // ratio_after
        strength.lanes(y.data(), strength_of);  // Eq. 15
        for (int l = 0; l < L && g + l < ni; ++l) {
          AccessoryTerms t;
          t.strength = strength_of[l];
          t.perceptibility = p[l];
          t.value = t.strength * t.perceptibility;  // Eq. 14
          if (t.value > step.terms.value) step = {{dir, I[l] * key_intensity, LightRole::Detail}, t};
        }
      }
      return step;
    });
    if (!worthAdding(current, best.terms, options)) break;
    const int best_index = [&] {
      for (int d = 0; d < grid.size(); ++d)
        if (grid.node(d).lon == best.light.direction.lon && grid.node(d).lat == best.light.direction.lat) return d;
      return -1;
    }();
    const Candidate c = best_index >= 0 ? cached(best_index) : candidate(best.light.direction);
    const double I = best.light.intensity / key_intensity;
    // The reference adds I * ratio to every element; only attached ones are ever read.
    for (std::size_t j = 0; j < na; ++j) detail_sum[attached[j]] += I * c.ratio[j];
    for (std::size_t i = 0; i < n; ++i) detail_vec[i] += I * c.vec[i];
    detail_intensity += I;
    details.push_back(best);
    taken.push_back(eyeVectorFromLonLat(best.light.direction));
    current = best.terms;
  }
  return details;
}

std::vector<AccessoryStep> planDetails(const DetailProblem& dp, const ViewContext& view, const SphericalGrid& grid,
                                       const AccessoryOptions& options, double key_intensity, AccessoryTerms* without) {
  return options.reference_evaluation ? planDetailsReference(dp, view, grid, options, key_intensity, without)
                                      : planDetailsFast(dp, view, grid, options, key_intensity, without);
}

float ratioOf(const glm::dvec3& n, const glm::dvec3& l) {
  return glm::dot(n, n) > 0.0 ? static_cast<float>(std::max(0.0, glm::dot(n, l))) : 1.0f;
}

}  // namespace

AccessoryResult planAccessoryLights(const ViewContext& view, const Light& key, std::span<const float> key_ill,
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
      if (view.samples.samples[k].visibility >= 1e-4f) index.push_back(k), pixel_of.push_back(static_cast<std::uint32_t>(p));
  }
  const std::size_t n = index.size();

  const auto t0 = Clock::now();
  FillProblem fp{std::vector<float>(n), std::vector<float>(n)};
  for (std::size_t i = 0; i < n; ++i) {
    fp.vis[i] = view.samples.samples[index[i]].visibility;
    fp.ill_key[i] = key_ill[index[i]];
  }
  const FillOutcome fills = planFills(fp, [&](LonLat d) {
    const std::vector<float> full = illuminance(d);
    std::vector<float> out(n);
    for (std::size_t i = 0; i < n; ++i) out[i] = full[index[i]];
    return out;
  }, grid, options, key_intensity);
  result.fills = fills.fills;
  result.fill_without = fills.without;
  result.fill_stop = fills.stop;
  result.fill_rejected = fills.rejected;
  result.fill_seconds = std::chrono::duration<double>(Clock::now() - t0).count();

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
    dp.detail_key.push_back(glm::dot(normal, normal) > 0.0 ? detailVector(tangentAngles(normal, l, v), 1.0, options.local)
                                                           : glm::dvec2(0.0));
  }
  result.details = planDetails(dp, view, grid, options, key_intensity, &result.detail_without);
  result.detail_seconds = std::chrono::duration<double>(Clock::now() - t1).count();
  return result;
}

AccessoryResult planAccessoryLightsSimplified(const ViewContext& view, const BasisIlluminance& basis, const Light& key,
                                              const SphericalGrid& grid, const AccessoryOptions& options,
                                              int normal_table_size) {
  using Clock = std::chrono::steady_clock;
  AccessoryResult result;
  const double key_intensity = key.intensity > 0.0 ? key.intensity : 1.0;
  const glm::dvec3 l = worldFromEye(view.frame, eyeVectorFromLonLat(key.direction));
  const std::size_t pixels = view.samples.pixels.size();

  // Per pixel and basis: visibility-weighted Ill; per pixel: its visibility (opacity).
  const auto t0 = Clock::now();
  const int K = basis.count();
  std::array<std::vector<float>, kMaxBasisCount> pixel_ill;
  for (int b = 0; b < K; ++b) pixel_ill[b].assign(pixels, 0.0f);
  std::vector<std::uint32_t> foreground;
  FillProblem fp;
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
    foreground.push_back(static_cast<std::uint32_t>(p));
    fp.vis.push_back(static_cast<float>(pixel_vis[p]));
  }
  const std::size_t n = foreground.size();
  auto interpolate = [&](LonLat d) {
    const BasisWeights beta = basisWeights(d, basis.layout);
    std::vector<float> out(n, 0.0f);
    for (int b = 0; b < K; ++b) {
      if (beta.w[b] == 0.0f) continue;
      for (std::size_t i = 0; i < n; ++i) out[i] += beta.w[b] * pixel_ill[b][foreground[i]];
    }
    return out;
  };
  fp.ill_key = interpolate(key.direction);
  const FillOutcome fills = planFills(fp, interpolate, grid, options, key_intensity);
  result.fills = fills.fills;
  result.fill_without = fills.without;
  result.fill_stop = fills.stop;
  result.fill_rejected = fills.rejected;
  result.fill_seconds = std::chrono::duration<double>(Clock::now() - t0).count();

  // The normal table: bins of the eye-frame normal, each with the weights of Eqs. 15 and
  // 16 summed over its samples (Ill_after and dL of the sample's pixel).
  const auto t1 = Clock::now();
  std::vector<double> pixel_after(pixels, 0.0), pixel_luminance(pixels, 0.0);
  for (std::size_t i = 0; i < n; ++i) pixel_after[foreground[i]] = fills.ill_after[i];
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
    dp.detail_key.push_back(detailVector(tangentAngles(normal, l, view.frame.back), 1.0, options.local));
  }
  if (unshaded_strength > 0.0) {  // homogeneous material: ratio 1 for every light, no w_detail
    dp.strength_weight.push_back(unshaded_strength);
    dp.perceptibility_weight.push_back(unshaded_percept);
    dp.normal.push_back(glm::dvec3(0.0));
    dp.to_eye.push_back(view.frame.back);
    dp.ratio_key.push_back(1.0f);
    dp.detail_key.push_back(glm::dvec2(0.0));
  }
  result.details = planDetails(dp, view, grid, options, key_intensity, &result.detail_without);
  result.detail_seconds = std::chrono::duration<double>(Clock::now() - t1).count();
  return result;
}

}  // namespace keylight
