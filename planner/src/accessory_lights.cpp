#include <keylight/planner/accessory_lights.h>
#include <keylight/planner/perception.h>
#include <keylight/planner/weighted_stats.h>

#include <tbb/parallel_for.h>

#include <chrono>
#include <cmath>

namespace keylight {
namespace {

// The samples that matter for the accessory objectives, pixel by pixel, with the
// light-independent quantities and the key light's effects precomputed.
struct SampleSet {
  std::vector<std::uint32_t> sample;  // index into view.samples.samples
  std::vector<std::uint32_t> pixel_begin;  // per listed pixel, into the arrays below; last = size
  std::vector<float> vis, ill_key, ratio_key;
  std::vector<glm::dvec3> normal, to_eye;
  std::vector<glm::dvec2> detail_key;  // Eq. 16's vector of the key light (intensity 1)
  std::vector<std::uint8_t> has_normal;
};

SampleSet collect(const ViewContext& view, const Light& key, std::span<const float> key_ill, const LocalShapeReading& reading) {
  SampleSet s;
  const glm::dvec3 l = worldFromEye(view.frame, eyeVectorFromLonLat(key.direction));
  for (const PixelComposite& px : view.samples.pixels) {
    const std::uint32_t begin = static_cast<std::uint32_t>(s.sample.size());
    for (std::uint32_t k = px.first_sample; k < px.first_sample + px.sample_count; ++k) {
      const ViewSample& vs = view.samples.samples[k];
      if (vs.visibility < 1e-4f) continue;
      const glm::dvec3 n(vs.normal);
      const bool has_normal = glm::dot(n, n) > 0.0;
      const glm::dvec3 v = glm::normalize(view.camera.position - glm::dvec3(vs.position));
      s.sample.push_back(k);
      s.vis.push_back(vs.visibility);
      s.ill_key.push_back(key_ill[k]);
      s.ratio_key.push_back(has_normal ? static_cast<float>(std::max(0.0, glm::dot(n, l))) : 1.0f);
      s.normal.push_back(n);
      s.to_eye.push_back(v);
      s.has_normal.push_back(has_normal ? 1 : 0);
      s.detail_key.push_back(has_normal ? detailVector(tangentAngles(n, l, v), 1.0, reading) : glm::dvec2(0.0));
    }
    if (s.sample.size() > begin) s.pixel_begin.push_back(begin);
  }
  s.pixel_begin.push_back(static_cast<std::uint32_t>(s.sample.size()));
  return s;
}

// Perceptibility of one sample's illuminance (Eq. 13's contrast_ill / dIll): the
// illuminance in 8-bit units over its just-noticeable difference (Eq. 2 with Ill for L),
// which grows with Ill and saturates where the 8-bit range does.
double illuminancePerceptibility(double ill_absolute) {
  const double x = perceivedLuminance8(ill_absolute);
  return x / justNoticeableDifference(x);
}

template <class Evaluate>
AccessoryStep bestCandidate(const SphericalGrid& grid, const std::vector<double>& intensities, const Evaluate& evaluate) {
  // Per direction the best intensity; then the first best direction in grid order, so the
  // choice does not depend on the thread count.
  std::vector<AccessoryStep> per_direction(grid.size());
  tbb::parallel_for(0, grid.size(), [&](int i) { per_direction[i] = evaluate(i, intensities); });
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

}  // namespace

AccessoryResult planAccessoryLights(const ViewContext& view, const Light& key, std::span<const float> key_ill,
                                    const IlluminanceSource& illuminance, const SphericalGrid& grid,
                                    const AccessoryOptions& options) {
  using Clock = std::chrono::steady_clock;
  AccessoryResult result;
  const SampleSet s = collect(view, key, key_ill, options.local);
  const std::size_t n = s.sample.size();
  const double key_intensity = key.intensity > 0.0 ? key.intensity : 1.0;

  // ---- Fill lights (section 4.2) ----
  const auto t0 = Clock::now();
  std::vector<double> fill_sum(n, 0.0);  // sum_f I_f Ill_f, intensities relative to the key
  double fill_intensity = 0.0;
  std::vector<std::size_t> shadowed;  // Eq. 12's scope: Ill_key below the threshold
  for (std::size_t i = 0; i < n; ++i)
    if (s.ill_key[i] < options.shadow_threshold) shadowed.push_back(i);

  auto fillTerms = [&](const std::vector<float>* candidate, double intensity) {
    AccessoryTerms t;
    const double total = 1.0 + fill_intensity + intensity;
    std::vector<double> x, y, w;
    x.reserve(shadowed.size()), y.reserve(shadowed.size()), w.reserve(shadowed.size());
    for (std::size_t i : shadowed) {
      const double added = fill_sum[i] + (candidate ? intensity * (*candidate)[i] : 0.0);
      x.push_back(s.ill_key[i]);
      y.push_back((s.ill_key[i] + added) / total);  // Ill_after
      w.push_back(s.vis[i]);
    }
    t.strength = weightedPearson(x, y, w);  // Eq. 12
    // Perceptibility in the image as rendered: the normalised Ill_after (the renderer
    // divides by the total intensity), so a fill that repeats the key changes nothing and
    // a fill never lowers P where its Ill is at least the key's.
    double num = 0.0, den = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const double added = fill_sum[i] + (candidate ? intensity * (*candidate)[i] : 0.0);
      num += s.vis[i] * illuminancePerceptibility((s.ill_key[i] + added) / total);
      den += s.vis[i];
    }
    t.perceptibility = den > 0.0 ? num / den : 0.0;  // Eq. 13
    t.value = t.strength * t.perceptibility;         // Eq. 11
    return t;
  };
  auto compact = [&](const std::vector<float>& full) {
    std::vector<float> out(n);
    for (std::size_t i = 0; i < n; ++i) out[i] = full[s.sample[i]];
    return out;
  };

  result.fill_without = fillTerms(nullptr, 0.0);
  AccessoryTerms current = result.fill_without;
  for (int added = 0; added < options.max_fill_lights; ++added) {
    const AccessoryStep best = bestCandidate(grid, options.fill_intensities, [&](int d, const std::vector<double>& intensities) {
      const LonLat dir = grid.node(d);
      const std::vector<float> ill = compact(illuminance(dir));
      AccessoryStep step{{dir, 0.0, LightRole::Fill}, {0.0, 0.0, -1.0}};
      for (double I : intensities) {
        const AccessoryTerms t = fillTerms(&ill, I);
        if (t.value > step.terms.value) step = {{dir, I * key_intensity, LightRole::Fill}, t};
      }
      return step;
    });
    if (!worthAdding(current, best.terms, options)) break;
    const std::vector<float> ill = compact(illuminance(best.light.direction));
    for (std::size_t i = 0; i < n; ++i) fill_sum[i] += best.light.intensity / key_intensity * ill[i];
    fill_intensity += best.light.intensity / key_intensity;
    result.fills.push_back(best);
    current = best.terms;
  }
  result.fill_seconds = std::chrono::duration<double>(Clock::now() - t0).count();

  // ---- Detail lights (section 4.3), given the key and the fills ----
  const auto t1 = Clock::now();
  std::vector<double> ill_after(n), dill(n);
  for (std::size_t i = 0; i < n; ++i) {
    ill_after[i] = (s.ill_key[i] + fill_sum[i]) / (1.0 + fill_intensity);
    dill[i] = justNoticeableDifference(perceivedLuminance8(ill_after[i]));
  }
  std::vector<double> detail_sum(n, 0.0);  // sum_d I_d ratio_d
  std::vector<glm::dvec2> detail_vec(n, glm::dvec2(0.0));
  double detail_intensity = 0.0;
  std::vector<std::size_t> attached;  // Eq. 15's scope: ratio_key below the threshold
  for (std::size_t i = 0; i < n; ++i)
    if (s.ratio_key[i] < options.ratio_threshold) attached.push_back(i);

  struct DetailCandidate {
    std::vector<float> ratio;
    std::vector<glm::dvec2> vec;  // unit intensity
  };
  auto detailCandidate = [&](LonLat dir) {
    const glm::dvec3 l = worldFromEye(view.frame, eyeVectorFromLonLat(dir));
    DetailCandidate c{std::vector<float>(n), std::vector<glm::dvec2>(n)};
    for (std::size_t i = 0; i < n; ++i) {
      if (!s.has_normal[i]) {
        c.ratio[i] = 1.0f;
        c.vec[i] = glm::dvec2(0.0);
        continue;
      }
      c.ratio[i] = static_cast<float>(std::max(0.0, glm::dot(s.normal[i], l)));
      c.vec[i] = detailVector(tangentAngles(s.normal[i], l, s.to_eye[i]), 1.0, options.local);
    }
    return c;
  };
  auto detailTerms = [&](const DetailCandidate* c, double intensity) {
    AccessoryTerms t;
    const double total = 1.0 + detail_intensity + intensity;
    auto ratioAfter = [&](std::size_t i) {
      return (s.ratio_key[i] + detail_sum[i] + (c ? intensity * c->ratio[i] : 0.0)) / total;
    };
    std::vector<double> x, y, w;
    for (std::size_t i : attached) {
      x.push_back(s.ratio_key[i]);
      y.push_back(ratioAfter(i));
      w.push_back(s.vis[i] * ill_after[i] / dill[i]);
    }
    t.strength = weightedPearson(x, y, w);  // Eq. 15
    double p = 0.0;
    for (std::size_t q = 0; q + 1 < s.pixel_begin.size(); ++q) {
      double luminance = 0.0;  // Eq. 1 composite of the pixel, for its dL (reading 1)
      for (std::uint32_t i = s.pixel_begin[q]; i < s.pixel_begin[q + 1]; ++i) luminance += s.vis[i] * ill_after[i] * ratioAfter(i);
      const double dl = justNoticeableDifference(perceivedLuminance8(luminance));
      for (std::uint32_t i = s.pixel_begin[q]; i < s.pixel_begin[q + 1]; ++i) {
        const glm::dvec2 v = s.detail_key[i] + detail_vec[i] + (c ? intensity * c->vec[i] : glm::dvec2(0.0));
        p += s.vis[i] * ill_after[i] * (glm::length(v) / total) / dl;  // Eq. 16
      }
    }
    t.perceptibility = p;
    t.value = t.strength * t.perceptibility;  // Eq. 14
    return t;
  };

  result.detail_without = detailTerms(nullptr, 0.0);
  current = result.detail_without;
  for (int added = 0; added < options.max_detail_lights; ++added) {
    const AccessoryStep best = bestCandidate(grid, options.detail_intensities, [&](int d, const std::vector<double>& intensities) {
      const LonLat dir = grid.node(d);
      const DetailCandidate c = detailCandidate(dir);
      AccessoryStep step{{dir, 0.0, LightRole::Detail}, {0.0, 0.0, -1.0}};
      for (double I : intensities) {
        const AccessoryTerms t = detailTerms(&c, I);
        if (t.value > step.terms.value) step = {{dir, I * key_intensity, LightRole::Detail}, t};
      }
      return step;
    });
    if (!worthAdding(current, best.terms, options)) break;
    const DetailCandidate c = detailCandidate(best.light.direction);
    const double I = best.light.intensity / key_intensity;
    for (std::size_t i = 0; i < n; ++i) {
      detail_sum[i] += I * c.ratio[i];
      detail_vec[i] += I * c.vec[i];
    }
    detail_intensity += I;
    result.details.push_back(best);
    current = best.terms;
  }
  result.detail_seconds = std::chrono::duration<double>(Clock::now() - t1).count();
  return result;
}

}  // namespace keylight
