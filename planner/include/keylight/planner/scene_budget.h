#pragma once
// Resolutions chosen from the scene instead of fixed maxima (model no more than a scene
// needs; measured in docs/speed-accuracy.md). The planner of section 5 scores a
// light on its own image (the depth buffer, 128^2 in the paper) through light volumes
// sampled at that image's samples: detail finer than either the volume's voxels or one
// pixel of that image cannot reach the objective.

#include <keylight/camera_paths/camera.h>
#include <keylight/render/classified_volume.h>
#include <keylight/render/memory_budget.h>
#include <keylight/render/volume.h>

#include <glm/glm.hpp>

namespace keylight {

// The pixel extent of the projection of the box [box_min, box_max] in a width x height
// image of the camera (perspective, the ray caster's): the larger of the bounding
// rectangle's width and height, clipped to the image. The whole image's larger side when
// a corner lies behind the eye.
double boxFootprintPixels(const glm::dvec3& box_min, const glm::dvec3& box_max, const Camera& camera, int width,
                          int height);

// Light-volume resolution (nodes along the longest axis, as buildExtinctionGrid takes it):
// no finer than the volume's largest dimension (a light volume finer than the voxels only
// interpolates them) nor than the box's footprint in the planner's image (the objective
// reads Ill at about one sample per pixel across the image, and the box's depth is of the
// order of its width), and no finer than max_resolution. At least 2.
int lightVolumeResolutionFor(const glm::ivec3& volume_dims, const glm::dvec3& box_min, const glm::dvec3& box_max,
                             const Camera& camera, int image_width, int image_height, int max_resolution);
int lightVolumeResolutionFor(const ClassifiedVolume& volume, const Camera& camera, int image_width, int image_height,
                             int max_resolution);

// The simplified planner's basis light volumes are never finer than this (measured on the
// chart, docs/speed-accuracy.md, "Is each default on the front": with the accurate check
// on the scene's own light volumes, the basis only ranks the candidates, which 64^3 does
// as well as 96^3 or 128^3 in less time; 32^3 does not, its key worse on 7 of 16 views).
inline constexpr int kMaxBasisLightVolume = 64;

// The accurate check's light volumes are the scene's own, no finer than this: the
// resolution the chart measured the check at (the shared scenes' 128^3,
// docs/speed-accuracy.md). A finer scene grid (256^3 for a 1024^2 frame of a 512-class
// volume) would cost the check eight times the sweep for a planner view of 128^2.
inline constexpr int kMaxCheckLightVolume = 128;
constexpr int checkLightVolumeResolution(int scene_resolution) {
  return scene_resolution < kMaxCheckLightVolume ? scene_resolution : kMaxCheckLightVolume;
}

// The simplified planner's light-volume resolution (the 13 basis volumes), `keylight
// plan`'s default: the footprint rule above at the planner's square image of view_size^2,
// no finer than the volume, than the scene's own light volumes (scene_resolution, the
// renderer's) or than kMaxBasisLightVolume. The accurate check after the search reads the
// scene's own light volumes (KeySearchSettings::accurate_check_model).
int plannerLightVolumeResolution(const ClassifiedVolume& volume, const Camera& camera, int view_size,
                                 int scene_resolution);

// The planner's level of a volume (volume_level.h): no axis longer than twice the
// planner's view (view_size pixels), so that a volume larger than 2 * view_size voxels
// across costs the planner what a volume of that size does, while those no larger are
// planned from themselves. Two voxels a pixel is what the 256-class volumes give the
// default 128^2 view, where the planner's accuracy is measured (docs/speed-accuracy.md,
// "The planner's volume level"). max_voxels_per_axis > 0 overrides the rule.
int plannerVolumeMaxVoxels(int view_size, int max_voxels_per_axis = 0);
Volume plannerVolumeLevel(const Volume& volume, int view_size, int max_voxels_per_axis = 0);

// What planning one view holds at its peak: the volume's samples, its level (when it is
// not the volume itself), the basis and the check's extinction grids at no more than the
// scene's light-volume resolution, and the planner's view samples of every sub-pixel phase.
MemoryEstimate planMemoryEstimate(const Volume& volume, const Volume& level, int light_volume_resolution, int view_size,
                                  int phases);

// The planner's image (the shadow term's depth buffer, section 5) no larger than the
// image it plans for: a shadow contour finer than the output's pixels is not seen.
int plannerImageSizeFor(int output_image_size, int max_size);

}  // namespace keylight
