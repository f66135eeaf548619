#pragma once
// Per-sample shading of section 3 (docs/rendering.md, "Shading and light roles"): diffuse
// only, light roles, plain inline functions over plain values so that a CUDA kernel can
// call them too.

#include <algorithm>

namespace keylight {

// Diffuse ratio of one light: max(0, n . l) for unit normal n and unit vector l toward
// the light; samples without a usable gradient (homogeneous material) count as facing
// every light (ratio 1), which keeps translucent interiors lit rather than black.
inline float diffuseRatio(float n_dot_l, bool has_normal) { return has_normal ? std::max(0.0f, n_dot_l) : 1.0f; }

// Intensity-weighted mean of the accessory lights' effects, accumulated per sample.
// fill_* over fill lights' Ill, detail_* over detail lights' ratio.
struct AccessoryTerms {
  float fill_weighted_ill = 0.0f;  // sum I_f Ill_f
  float fill_intensity = 0.0f;     // sum I_f
  float detail_weighted_ratio = 0.0f;
  float detail_intensity = 0.0f;
};

// Ill_after and ratio_after of one key light k mixed with the accessories, as
// docs/rendering.md, "Shading and light roles", gives them:
// Ill_after = (I_k Ill_k + sum I_f Ill_f) / (I_k + sum I_f) and
// ratio_after = (I_k ratio_k + sum I_d ratio_d) / (I_k + sum I_d).
inline float illuminanceAfter(float key_intensity, float key_ill, const AccessoryTerms& acc) {
  const float den = key_intensity + acc.fill_intensity;
  return den > 0.0f ? (key_intensity * key_ill + acc.fill_weighted_ill) / den : 0.0f;
}
inline float ratioAfter(float key_intensity, float key_ratio, const AccessoryTerms& acc) {
  const float den = key_intensity + acc.detail_intensity;
  return den > 0.0f ? (key_intensity * key_ratio + acc.detail_weighted_ratio) / den : 0.0f;
}

// Brightness normalisation (docs/rendering.md): the shade of a sample is
// ambient + (1 - ambient) * diffuse with diffuse = Ill_after * ratio_after in [0, 1], so
// intensities are relative and adding a light never over-exposes; several key lights
// (the baseline rigs) average their diffuse terms weighted by intensity.
inline float shadeFactor(float diffuse, float ambient) { return ambient + (1.0f - ambient) * diffuse; }

}  // namespace keylight
