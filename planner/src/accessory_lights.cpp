#include <keylight/planner/accessory_lights.h>
#include <keylight/planner/perception.h>
#include <keylight/planner/weighted_stats.h>

#include <tbb/parallel_for.h>

#include <chrono>
#include <cmath>
#include <numbers>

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
// entries is exact to 1e-6 relative).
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

template <class Evaluate>
AccessoryStep bestCandidate(const SphericalGrid& grid, const Evaluate& evaluate) {
  // Per direction the best intensity; then the first best direction in grid order, so the
  // choice does not depend on the thread count.
  std::vector<AccessoryStep> per_direction(grid.size());
  tbb::parallel_for(0, grid.size(), [&](int i) { per_direction[i] = evaluate(i); });
  AccessoryStep best = per_direction[0];
  for (const auto& c : per_direction)
    if (c.terms.value > best.terms.value) best = c;
  return best;
}

bool worthAdding(const AccessoryTerms& before, const AccessoryTerms& after, const AccessoryOptions& o) {
  if (after.strength < o.min_strength) return false;
  if (before.value <= 0.0) return after.value > 0.0;
  return (after.value - before.value) / before.value >= o.min_gain;
}

struct FillOutcome {
  std::vector<AccessoryStep> fills;
  AccessoryTerms without;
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
    for (std::size_t i = 0; i < n; ++i) {
      num += fp.vis[i] * illuminancePerceptibility(after(i));
      den += fp.vis[i];
    }
    t.perceptibility = den > 0.0 ? num / den : 0.0;  // Eq. 13
    t.value = t.strength * t.perceptibility;         // Eq. 11
    return t;
  };

  FillOutcome out;
  out.without = terms(nullptr, 0.0);
  AccessoryTerms current = out.without;
  for (int added = 0; added < options.max_fill_lights; ++added) {
    const AccessoryStep best = bestCandidate(grid, [&](int d) {
      const LonLat dir = grid.node(d);
      const std::vector<float> ill = source(dir);
      AccessoryStep step{{dir, 0.0, LightRole::Fill}, {0.0, 0.0, -1.0}};
      for (double I : options.fill_intensities) {
        const AccessoryTerms t = terms(&ill, I);
        if (t.value > step.terms.value) step = {{dir, I * key_intensity, LightRole::Fill}, t};
      }
      return step;
    });
    if (!worthAdding(current, best.terms, options)) break;
    const std::vector<float> ill = source(best.light.direction);
    const double I = best.light.intensity / key_intensity;
    for (std::size_t i = 0; i < n; ++i) fill_sum[i] += I * ill[i];
    fill_intensity += I;
    out.fills.push_back(best);
    current = best.terms;
  }
  out.ill_after.resize(n);
  for (std::size_t i = 0; i < n; ++i) out.ill_after[i] = (fp.ill_key[i] + fill_sum[i]) / (1.0 + fill_intensity);
  return out;
}

// Section 4.3: detail lights one at a time, given the key and the fills.
std::vector<AccessoryStep> planDetails(const DetailProblem& dp, const ViewContext& view, const SphericalGrid& grid,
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
  for (int added = 0; added < options.max_detail_lights; ++added) {
    const AccessoryStep best = bestCandidate(grid, [&](int d) {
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
    current = best.terms;
  }
  return details;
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
  std::array<std::vector<float>, 8> pixel_ill;
  for (auto& v : pixel_ill) v.assign(pixels, 0.0f);
  std::vector<std::uint32_t> foreground;
  FillProblem fp;
  for (std::size_t p = 0; p < pixels; ++p) {
    const PixelComposite& px = view.samples.pixels[p];
    double vis = 0.0;
    std::array<double, 8> sum{};
    for (std::uint32_t k = px.first_sample; k < px.first_sample + px.sample_count; ++k) {
      const float v = view.samples.samples[k].visibility;
      vis += v;
      for (int b = 0; b < 8; ++b) sum[b] += static_cast<double>(v) * basis.ill[b][k];
    }
    if (vis <= 0.0) continue;
    foreground.push_back(static_cast<std::uint32_t>(p));
    fp.vis.push_back(static_cast<float>(vis));
    for (int b = 0; b < 8; ++b) pixel_ill[b][p] = static_cast<float>(sum[b] / vis);
  }
  const std::size_t n = foreground.size();
  auto interpolate = [&](LonLat d) {
    const BasisWeights beta = basisWeights(d);
    std::vector<float> out(n, 0.0f);
    for (int b = 0; b < 8; ++b) {
      if (beta.w[b] == 0.0f) continue;
      for (std::size_t i = 0; i < n; ++i) out[i] += beta.w[b] * pixel_ill[b][foreground[i]];
    }
    return out;
  };
  fp.ill_key = interpolate(key.direction);
  const FillOutcome fills = planFills(fp, interpolate, grid, options, key_intensity);
  result.fills = fills.fills;
  result.fill_without = fills.without;
  result.fill_seconds = std::chrono::duration<double>(Clock::now() - t0).count();

  // The normal table: bins of the eye-frame normal, each with the weights of Eqs. 15 and
  // 16 summed over its samples (Ill_after and dL of the sample's pixel).
  const auto t1 = Clock::now();
  std::vector<double> pixel_after(pixels, 0.0), pixel_luminance(pixels, 0.0);
  for (std::size_t i = 0; i < n; ++i) pixel_after[foreground[i]] = fills.ill_after[i];
  for (std::size_t p = 0; p < pixels; ++p) {
    const PixelComposite& px = view.samples.pixels[p];
    for (std::uint32_t k = px.first_sample; k < px.first_sample + px.sample_count; ++k) {
      const ViewSample& s = view.samples.samples[k];
      pixel_luminance[p] += s.visibility * pixel_after[p] * ratioOf(glm::dvec3(s.normal), l);
    }
  }
  const int S = normal_table_size;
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
      if (glm::dot(s.normal, s.normal) == 0.0f) {
        unshaded_strength += s.visibility * ill / dill;
        unshaded_percept += s.visibility * ill / dl;
        continue;
      }
      const glm::dvec3 ne = eyeFromWorld(view.frame, glm::dvec3(s.normal));
      const double theta = std::acos(std::clamp(ne.z, -1.0, 1.0)), phi = std::atan2(ne.y, ne.x);
      const int it = std::min(S - 1, static_cast<int>(theta / std::numbers::pi * S));
      const int ip = std::min(S - 1, static_cast<int>((phi + std::numbers::pi) / (2.0 * std::numbers::pi) * S));
      const std::size_t b = static_cast<std::size_t>(it) * S + ip;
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
