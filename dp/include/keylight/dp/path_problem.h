#pragma once
// The input and output of the path solver (paper section 4.4, docs/dp.md): one objective
// slice per frame over a set of unit directions, bounds on how fast the chosen direction
// may move between frames, and the chosen node per frame.

#include <glm/vec3.hpp>

#include <optional>
#include <vector>

namespace keylight {

// One frame. value[n] is the objective of node n (higher is better; NaN forbids the node;
// infinite values are rejected, since +inf and -inf on one path would sum to NaN).
// direction[n] is the node's unit vector in whatever frame the bounds should hold in:
// world directions bound the light's motion in the world, eye-frame directions bound it
// relative to the camera (docs/dp.md "World frame or eye frame"). Frames may have
// different node counts and different directions.
struct PathSlice {
  std::vector<float> value;
  std::vector<glm::dvec3> direction;
};

struct PathProblem {
  std::vector<PathSlice> slices;
};

// Bounds on the path, as great-circle angles in radians (docs/dp.md "Bounds").
//  C1: stepAngle(d[t], d[t+1]) <= max_step_rad for every t.
//  C2 (when max_turn_rad is set): turnAngle(d[t-1], d[t], d[t+1]) <= max_turn_rad for
//      every interior t, i.e. the next direction stays within max_turn_rad of where the
//      previous step, continued along its great circle, would have taken it.
// max_step_rad >= pi leaves the speed unbounded; max_turn_rad >= pi leaves turns free.
struct PathBounds {
  double max_step_rad = 0.0;
  std::optional<double> max_turn_rad;
};

struct PathSolution {
  std::vector<int> node;         // chosen node index per frame (indices into that frame)
  double total_value = 0.0;      // sum over frames of value[t][node[t]], in double, frame order
  std::vector<double> step_rad;  // stepAngle of each of the frames-1 steps
  std::vector<double> turn_rad;  // turnAngle at each of the frames-2 interior frames
};

// Great-circle angle between two directions, in [0, pi]: atan2(|a x b|, a . b), accurate
// at every angle (acos(a . b) loses half the digits near 0 and pi). Scale-invariant, so
// a and b need not be exactly unit.
double stepAngle(const glm::dvec3& a, const glm::dvec3& b);

// Where a light moving at constant angular velocity from a to b would be one step later:
// b rotated by the rotation that takes a to b (about a x b), which works out to
// 2 (a . b) b - a (a reflected through b along their great circle); no special case for
// a == b (gives b) or a == -b (gives a). a and b unit.
glm::dvec3 predictedDirection(const glm::dvec3& a, const glm::dvec3& b);

// Angular acceleration at b on the path a -> b -> c: stepAngle(predictedDirection(a, b), c),
// the change of the velocity vector, direction and speed together. 0 when the path
// continues along the great circle through a and b at the same speed; 10 degrees when a
// 10 degree step is followed by a stop.
double turnAngle(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c);

}  // namespace keylight
