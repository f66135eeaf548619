#pragma once
// What Keylight reads of a ParaView state file (.pvsm, the XML that ParaView 5.9-5.12
// saves): the render view, its camera animation, and the volume it shows with the
// volume's transfer function as ParaView stores it. The values stay ParaView's own (the
// transfer function as node lists, the play mode as ParaView names it); render/ turns
// them into a scene. docs/file-formats.md "ParaView state" lists what is read.

#include <keylight/camera_paths/camera_path.h>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace keylight {

// The animation scene and its camera cue ("Interpolate Camera" mode).
struct ParaViewCameraAnimation {
  // Key times as fractions of the whole animation, in [0, 1]: the cue's own normalised
  // key times mapped through the cue's start and end.
  std::vector<CameraKeyframe> keyframes;
  KeyframeInterpolation interpolation = KeyframeInterpolation::Spline;
  enum class PlayMode { Sequence, RealTime };
  PlayMode play_mode = PlayMode::Sequence;
  int number_of_frames = 10;  // Sequence: the frames ParaView plays, evenly spaced
  double duration_s = 10.0;   // Real Time: the animation's length in seconds

  // The animation's length when played at fps frames per second. A Sequence of N frames
  // lasts (N - 1) / fps, so that sampling it at fps gives ParaView's N frames; Real Time
  // lasts its duration.
  double durationAt(double fps) const;
  // The path in seconds at fps: key k at keyframes[k].time * durationAt(fps).
  CameraPath pathAt(double fps) const;
};

// The volume representation of the render view, and its transfer function.
struct ParaViewVolume {
  std::filesystem::path file;          // the reader's file, found as described in the docs
  std::string reader;                  // the reader proxy's type, for messages (e.g. "NrrdReader")
  std::string name;                    // the reader's name in the pipeline browser
  std::vector<double> rgb_points;      // PVLookupTable.RGBPoints: x, r, g, b, ...
  std::string color_space = "RGB";     // PVLookupTable.ColorSpace, as ParaView names it
  std::vector<double> opacity_points;  // PiecewiseFunction.Points: x, opacity, midpoint, sharpness, ...
  double scalar_opacity_unit_distance = 1.0;
  double ambient = 0.0;
};

struct ParaViewState {
  std::filesystem::path file;
  Camera view_camera;  // the render view's camera when the state was saved
  int view_width = 0, view_height = 0;
  glm::dvec3 background{0.0};
  std::optional<ParaViewCameraAnimation> animation;  // absent: no camera cue Keylight can play
  // Why a camera cue with keyframes could not be read ("FILE: problem", one line), or "":
  // a mode other than "Interpolate Camera", fewer than two keyframes, key times outside
  // [0, 1] or shared by two keyframes, a Snap To TimeSteps scene. Only an animation needs
  // the cue, so this is an error there, not when the state is read.
  std::string animation_problem;
  std::optional<ParaViewVolume> volume;  // absent: no visible volume representation
};

// Reads a state. Throws std::runtime_error "FILE: problem" (one line) for a file that is
// not a ParaView state, a render view with parallel projection, a volume drawn from a
// filter or read from a file Keylight cannot read, and a volume file that cannot be found.
ParaViewState readParaViewState(const std::filesystem::path& file);

// Whether a file name is a ParaView state (its extension is .pvsm).
bool isParaViewState(const std::filesystem::path& file);

}  // namespace keylight
