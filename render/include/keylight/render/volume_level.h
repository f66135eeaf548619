#pragma once
// Coarser levels of a volume, for work whose footprint is coarser than the voxels: the
// planner looks at a 128^2 view through 64^3 basis light volumes, and a 1024^3 volume
// gives it nothing that a 256^3 level of the same volume does not (docs/rendering.md,
// "Volume levels"; measured in docs/speed-accuracy.md). The final frames are always
// rendered from the volume itself.

#include <keylight/render/volume.h>

namespace keylight {

// The volume resampled to `dims` nodes (each at most the volume's own) over the same
// bounds: node i of n sits at voxel coordinate i * (voxels - 1) / (n - 1) and is the tent-
// weighted mean of the voxels within one node spacing of it, in the volume's own type
// (rounded to nearest for integer types). dims equal to the volume's give the volume
// itself, sharing its samples.
Volume resampleVolume(const Volume& volume, const glm::ivec3& dims);

// The dims of the first level whose every axis is at most max_voxels_per_axis: axes
// longer than that are halved (n -> ceil(n / 2) nodes over the same bounds) until
// they fit; shorter axes keep their size.
glm::ivec3 levelDims(const glm::ivec3& dims, int max_voxels_per_axis);

// resampleVolume(volume, levelDims(volume.dims, max_voxels_per_axis)).
Volume volumeLevel(const Volume& volume, int max_voxels_per_axis);

}  // namespace keylight
