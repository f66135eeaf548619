#pragma once
// Multidirectional occlusion (Soltészová et al. 2010, as used in section 3 of the paper):
// the illuminance Ill that a directional light delivers to every point of the volume,
// propagated slice by slice along the light through a cone of given aperture.

#include <keylight/render/classified_volume.h>
#include <keylight/render/light_sweep_math.h>
#include <keylight/render/sampling.h>
#include <keylight/render/view_samples.h>

#include <glm/glm.hpp>

#include <algorithm>
#include <array>
#include <cstdlib>
#include <new>
#include <span>
#include <utility>
#include <vector>

namespace keylight {

// The light-volume settings' defaults, one place for the scene file, the renderer and the
// planner (the scene's "light_volume" object, docs/file-formats.md): the cone of the
// multidirectional occlusion, a full angle of 60 deg (section 3), and the lookup offset,
// in light-grid cells toward the light, against surfaces shadowing themselves.
inline constexpr double kDefaultConeAperture = 1.0471975511965976;  // pi / 3, radians
inline constexpr double kDefaultLookupOffsetCells = 2.0;

// How light volumes are built and read: the scene's "light_volume" object, field for
// field, from the scene file to the ray caster and the planner.
struct LightingSettings {
  int light_volume_resolution = 128;                       // nodes per axis, capped by the volume's own size
  double cone_aperture = kDefaultConeAperture;             // full cone angle, radians (JSON aperture_deg)
  double lookup_offset_cells = kDefaultLookupOffsetCells;  // Ill read this many light-grid cells toward the light
};

// Extinction (per world unit) on the light-volume grid: nodes spanning the volume's
// bounds, at most `resolution` per axis and never more than the volume's own voxels.
// Built once per classified volume and grid; shared by every light direction.
struct ExtinctionGrid {
  glm::ivec3 dims{0};
  glm::dvec3 origin{0.0};   // world position of node (0, 0, 0) = volume bounds min
  glm::dvec3 spacing{1.0};  // world distance between nodes
  // tau slice-major along each axis a (LightVolumeView's layout), for the sweeps; along z
  // that is the plain x-fastest order.
  std::array<std::vector<float>, 3> tau_by_axis;
  std::size_t nodeCount() const { return static_cast<std::size_t>(dims.x) * dims.y * dims.z; }
};

// The axis a light's sweep propagates along: the one most aligned with the light.
int lightSweepAxis(const glm::dvec3& to_light);

// Which of the three slice-major copies of tau to keep (ExtinctionGrid::tau_by_axis): a
// frame whose lights all sweep along one axis needs one copy, a third of the memory.
using SweepAxes = std::array<bool, 3>;
inline constexpr SweepAxes kAllSweepAxes{true, true, true};
// The axes the lights of a frame sweep along (world directions toward each light).
SweepAxes sweepAxesOf(const std::vector<glm::dvec3>& to_lights);

// Each node averages the voxel extinctions within its cell (a tent filter one node
// spacing wide), so thin structures keep their optical depth when the grid is coarser.
// Only the copies of tau for `axes` are kept; a light volume along another axis is then
// std::invalid_argument.
ExtinctionGrid buildExtinctionGrid(const ClassifiedVolume& volume, int resolution, SweepAxes axes = kAllSweepAxes);

// Read-only view of a light volume for the per-sample lookup (plain data, so a CUDA
// kernel can take it by value). Storage is slice-major along the propagation axis a:
// node (i_a, i_b, i_c) at (i_a * n_c + i_c) * n_b + i_b, b = a+1, c = a+2 (mod 3), so
// the sweep writes contiguously. Slice k holds the light of rays through its nodes
// displaced by slice_offset[k] in the slice plane (see buildLightVolume), so a lookup
// at in-slice position y reads slice k at y - slice_offset[k].
struct LightVolumeView {
  const float* ill = nullptr;
  glm::ivec3 dims{0};
  int axis = 2;                             // propagation axis a; b = a+1, c = a+2 (mod 3)
  const glm::vec2* slice_offset = nullptr;  // per slice, in (b, c) grid units
};

// Bilinear illuminance in one slice of n_b x n_c nodes (rows row_stride floats apart) at
// in-slice grid position (u_b, u_c), clamped to the slice (light_sweep_math.h).
inline float sampleLightSlice(const float* slice, std::size_t row_stride, int nb, int nc, float ub, float uc) {
  return light_sweep_math::kl_sample_light_slice(slice, static_cast<long>(row_stride), nb, nc, ub, uc);
}

// Trilinear illuminance at light-grid coordinate g (inside [0, dims - 1]), honouring the
// per-slice offsets: bilinear in the two slices around g, then linear between them
// (light_sweep_math.h).
inline float sampleLightVolume(const LightVolumeView& v, const glm::vec3& g) {
  const int a = v.axis, b = (a + 1) % 3, c = (a + 2) % 3;
  static_assert(sizeof(glm::vec2) == 2 * sizeof(float), "slice offsets are read as pairs of floats");
  return light_sweep_math::kl_sample_light_volume(v.ill, reinterpret_cast<const float*>(v.slice_offset), v.dims[a],
                                                  v.dims[b], v.dims[c], g[a], g[b], g[c]);
}

// Storage for a light volume's nodes: every node is written by the sweep, so the
// allocation is not zero-filled, and large blocks are 2 MiB-aligned with transparent huge
// pages requested (Linux), so that a fresh 8 MiB volume costs a handful of page faults
// instead of 2048 (in a virtual machine each fault is a trap: at 128^3, with 4 KiB pages,
// the faults are most of a render's light-volume time).
// The allocation behind LightVolumeAllocator; free it with std::free.
void* allocateLightVolumeBytes(std::size_t bytes);

template <class T>
struct LightVolumeAllocator {
  using value_type = T;
  LightVolumeAllocator() = default;
  template <class U>
  LightVolumeAllocator(const LightVolumeAllocator<U>&) {}
  T* allocate(std::size_t n) { return static_cast<T*>(allocateLightVolumeBytes(n * sizeof(T))); }
  void deallocate(T* p, std::size_t) { std::free(p); }
  template <class U>
  void construct(U* p) {
    ::new (static_cast<void*>(p)) U;  // default-initialised: no zero fill
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
  template <class U>
  bool operator==(const LightVolumeAllocator<U>&) const {
    return true;
  }
};
using LightVolumeStorage = std::vector<float, LightVolumeAllocator<float>>;

// Illuminance in [0, 1] on the extinction grid's nodes for one directional light.
struct LightVolume {
  glm::ivec3 dims{0};
  glm::dvec3 origin{0.0};
  glm::dvec3 spacing{1.0};
  glm::dvec3 to_light{0.0, 0.0, 1.0};   // world unit vector toward the light
  double aperture = 0.0;                // full cone angle, radians
  LightVolumeStorage ill;               // slice-major along `axis` (LightVolumeView)
  int axis = 2;                         // the propagation axis
  std::vector<glm::vec2> slice_offset;  // per slice along axis (LightVolumeView)

  LightVolumeView view() const { return {ill.data(), dims, axis, slice_offset.data()}; }
  // Grid coordinate of a world point.
  glm::dvec3 gridCoordinate(const glm::dvec3& world) const { return (world - origin) / spacing; }
  // Trilinear Ill at a world point; 1 outside the grid (nothing attenuates out there).
  float illuminanceAt(const glm::dvec3& world) const;
  // Ill as the renderer shades with it: read offset_cells light-grid cells (the largest
  // node spacing) toward the light, against self-shadowing (LightingSettings::
  // lookup_offset_cells). The planner uses this so that it scores what is rendered.
  float shadingIlluminanceAt(const glm::dvec3& world, double offset_cells) const {
    const double cell = std::max({spacing.x, spacing.y, spacing.z});
    return illuminanceAt(world + offset_cells * cell * to_light);
  }
};

// Propagates light entering the grid's box along -to_light. Between consecutive slices
// perpendicular to the axis most aligned with the light, each node receives the
// previous slice's illuminance averaged over the cone's cross-section (a disk of radius
// ds * tan(aperture / 2) perpendicular to the light, around the upstream point ds away,
// which is followed to the nearest node Bresenham-style so that repeated resampling does
// not blur), attenuated by exp(-ds * tau) with tau averaged over the step (trapezoid
// rule). Aperture 0 is a Beer-Lambert march toward the light (a hard shadow). Because the
// spread is applied slice after slice, the penumbra grows like a diffusion with the
// distance to the occluder, monotonically with the aperture. Threads: rows of a slice.
LightVolume buildLightVolume(const ExtinctionGrid& extinction, const glm::dvec3& to_light, double aperture);

// The same sweep, read at the samples instead of stored: for every sample, the value of
// buildLightVolume(extinction, to_light, aperture).shadingIlluminanceAt(position,
// offset_cells), bit for bit, without the volume (8 MiB at 128^3, most of it never read
// by a 128^2 view). Each sample is read while the two slices around it are in the sweep's
// buffers, so the lookups stay in cache. This is what the planner needs per candidate
// direction (accurate evaluation, basis).
std::vector<float> sweepShadingIlluminance(const ExtinctionGrid& extinction, const glm::dvec3& to_light,
                                           double aperture, double offset_cells, std::span<const ViewSample> samples);

}  // namespace keylight
