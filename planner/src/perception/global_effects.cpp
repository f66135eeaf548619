#include <keylight/planner/global_effects.h>
#include <keylight/planner/objectives.h>
#include <keylight/planner/slice_engine.h>
#include <keylight/planner/view_phases.h>

#include <tbb/parallel_for.h>

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace keylight {
namespace {

constexpr double kPi = std::numbers::pi;

// Every light sweep of the planner: on the model's backend (the CPU when it names none).
std::vector<std::vector<float>> sweeps(const LightingModel& model, std::span<const glm::dvec3> to_lights,
                                       double aperture, std::span<const ViewSample> samples) {
  if (!model.extinction) throw std::invalid_argument("LightingModel needs an extinction grid");
  const SliceEngine& engine = model.engine ? *model.engine : cpuSliceEngine();
  return engine.shadingIlluminance(*model.extinction, to_lights, aperture, model.lookup_offset_cells, samples);
}

}  // namespace

std::vector<float> accurateIlluminance(const ViewContext& view, const LightingModel& model,
                                       const glm::dvec3& to_light) {
  return std::move(sweeps(model, {&to_light, 1}, model.cone_aperture, view.samples.samples).front());
}

int basisCount(BasisLayout layout) { return layout == BasisLayout::TwoRings ? 13 : 8; }

const char* basisLayoutName(BasisLayout layout) { return layout == BasisLayout::TwoRings ? "two-rings" : "paper-mean"; }

BasisLayout basisLayoutFromName(const std::string& name) {
  if (name == "paper-mean") return BasisLayout::PaperMean;
  if (name == "two-rings") return BasisLayout::TwoRings;
  throw std::invalid_argument("unknown basis layout \"" + name + "\" (paper-mean, two-rings)");
}

std::vector<std::vector<LonLat>> basisDirections(BasisLayout layout) {
  std::vector<std::vector<LonLat>> d = {{{0.0, 0.0}}};
  for (int k = 0; k < 6; ++k) d.push_back({{k * kPi / 3.0, kPi / 6.0}});
  if (layout == BasisLayout::TwoRings) {
    for (int k = 0; k < 6; ++k) d.push_back({{k * kPi / 3.0, kPi / 3.0}});
  } else {
    d.emplace_back();
    for (int k = 0; k < 6; ++k) d.back().push_back({k * kPi / 3.0, kPi / 3.0});
  }
  return d;
}

namespace {

// The basis from the 13 two-ring volumes' Ill (ill[i]: direction i of the two-ring layout).
BasisIlluminance basisFromRings(std::vector<std::vector<float>> ill, BasisLayout layout) {
  BasisIlluminance basis;
  basis.layout = layout;
  if (layout == BasisLayout::TwoRings) {
    for (int i = 0; i < 13; ++i) basis.ill[i] = std::move(ill[i]);
    return basis;
  }
  for (int i = 0; i < 7; ++i) basis.ill[i] = std::move(ill[i]);
  basis.ill[7].assign(basis.ill[0].size(), 0.0f);
  for (int i = 7; i < 13; ++i)
    for (std::size_t s = 0; s < basis.ill[7].size(); ++s) basis.ill[7][s] += ill[i][s] / 6.0f;
  return basis;
}

// The 13 light volumes, the same for both layouts: the two-ring layout's directions (pole,
// six at pi/6, six at pi/3), one each, in world coordinates.
std::vector<glm::dvec3> ringLights(const EyeFrame& frame) {
  std::vector<glm::dvec3> lights;
  for (const auto& d : basisDirections(BasisLayout::TwoRings))
    lights.push_back(worldFromEye(frame, eyeVectorFromLonLat(d.front())));
  return lights;
}

}  // namespace

BasisIlluminance basisIlluminance(const ViewContext& view, const LightingModel& model, BasisLayout layout) {
  return basisFromRings(sweeps(model, ringLights(view.frame), model.basis_aperture, view.samples.samples), layout);
}

StackedSamples stackSamples(std::span<const ViewContext> views) {
  StackedSamples stacked;
  stacked.first.push_back(0);
  for (const ViewContext& v : views) stacked.first.push_back(stacked.first.back() + v.samples.samples.size());
  stacked.samples.reserve(stacked.first.back());
  for (const ViewContext& v : views)
    stacked.samples.insert(stacked.samples.end(), v.samples.samples.begin(), v.samples.samples.end());
  return stacked;
}

std::vector<float> accurateIlluminance(const StackedSamples& samples, const LightingModel& model,
                                       const glm::dvec3& to_light) {
  return std::move(sweeps(model, {&to_light, 1}, model.cone_aperture, samples.samples).front());
}

std::vector<BasisIlluminance> basisIlluminance(std::span<const ViewContext> views, const LightingModel& model,
                                               BasisLayout layout) {
  if (!model.extinction) throw std::invalid_argument("LightingModel needs an extinction grid");
  if (views.size() == 1) return {basisIlluminance(views[0], model, layout)};
  if (!shareEyeFrame(views)) throw std::invalid_argument("basisIlluminance: the views must share an eye frame");
  const StackedSamples stacked = stackSamples(views);
  const std::vector<std::vector<float>> ill =
      sweeps(model, ringLights(views[0].frame), model.basis_aperture, stacked.samples);
  std::vector<BasisIlluminance> bases;
  for (std::size_t v = 0; v < views.size(); ++v) {
    std::vector<std::vector<float>> part(ill.size());
    for (std::size_t i = 0; i < ill.size(); ++i)
      part[i].assign(ill[i].begin() + static_cast<std::ptrdiff_t>(stacked.first[v]),
                     ill[i].begin() + static_cast<std::ptrdiff_t>(stacked.first[v + 1]));
    bases.push_back(basisFromRings(std::move(part), layout));
  }
  return bases;
}

BasisWeights basisWeights(LonLat direction, BasisLayout layout) {
  BasisWeights b;
  const double lat = std::max(0.0, direction.lat);
  // Longitude position on a ring of six: between ring nodes k0 and k0 + 1.
  double u = std::fmod(direction.lon / (kPi / 3.0), 6.0);
  if (u < 0.0) u += 6.0;
  const int k0 = static_cast<int>(std::floor(u)) % 6, k1 = (k0 + 1) % 6;
  const float f = static_cast<float>(u - std::floor(u));
  // The outer basis at weight t: the mean, or the pi/3 ring's two neighbours.
  auto outer = [&](float t) {
    if (layout == BasisLayout::TwoRings) {
      b.w[7 + k0] += t * (1.0f - f);
      b.w[7 + k1] += t * f;
    } else {
      b.w[7] = t;
    }
  };
  if (lat >= kPi / 3.0) {
    outer(1.0f);
  } else if (lat <= kPi / 6.0) {
    const float t = static_cast<float>(lat / (kPi / 6.0));  // 0 at the pole
    b.w[0] = 1.0f - t;
    b.w[1 + k0] += t * (1.0f - f);
    b.w[1 + k1] += t * f;
  } else {
    const float t = static_cast<float>((lat - kPi / 6.0) / (kPi / 6.0));  // 0 on the pi/6 ring
    b.w[1 + k0] += (1.0f - t) * (1.0f - f);
    b.w[1 + k1] += (1.0f - t) * f;
    outer(t);
  }
  return b;
}

std::vector<float> interpolatedIlluminance(const BasisIlluminance& basis, LonLat direction) {
  const BasisWeights b = basisWeights(direction, basis.layout);
  std::vector<float> out(basis.ill[0].size(), 0.0f);
  for (int k = 0; k < basis.count(); ++k) {
    if (b.w[k] == 0.0f) continue;
    const float w = b.w[k];
    const std::vector<float>& src = basis.ill[k];
    for (std::size_t s = 0; s < out.size(); ++s) out[s] += w * src[s];
  }
  return out;
}

}  // namespace keylight
