// ringleader: basic types and status codes. Quantities are nondimensional, as in the paper.
#pragma once

#include <Eigen/Core>
#include <cstdint>

// Capacity knobs (compile-time; the embedded profile sets them, see docs/firmware.md). Each is
// only the default of a template parameter or array size: defining none changes nothing.
#ifndef RINGLEADER_DEFAULT_MAX_OBSTACLES
#define RINGLEADER_DEFAULT_MAX_OBSTACLES 16  ///< Controller / Stepper / Onboard obstacle latches
#endif
#ifndef RINGLEADER_DEFAULT_MAX_NEIGHBOURS
#define RINGLEADER_DEFAULT_MAX_NEIGHBOURS 64  ///< Onboard: others a robot holds
#endif
#ifndef RINGLEADER_MAX_PROGRAM_CODE
#define RINGLEADER_MAX_PROGRAM_CODE 64  ///< force-program instructions (docs/design.md)
#endif
#ifndef RINGLEADER_MAX_PROGRAM_STACK
#define RINGLEADER_MAX_PROGRAM_STACK 16  ///< force-program stack depth
#endif

namespace ringleader {

/// A point or vector in the plane.
template <class S>
using Vec2 = Eigen::Matrix<S, 2, 1>;

/// Status flags returned by every control step (bitwise OR). kOk means nothing worth noting.
/// The step never throws; it reports here instead and always returns a finite force.
enum StatusFlag : std::uint32_t {
  kOk = 0,
  kInsideEllipse = 1u << 0,        ///< r_k <= r_floor: on or in the least-area ellipse (paper-notes 5)
  kNonFiniteInput = 1u << 1,       ///< a NaN/Inf input was ignored (own state, neighbour, leader)
  kExpressionNonFinite = 1u << 2,  ///< a force program gave NaN/Inf; that component was set to 0
  kSaturated = 1u << 3,            ///< |f| was scaled down to max_force (paper-notes 7)
  kAtCentre = 1u << 4,             ///< robot exactly at the circle's centre (Lemma 1 excludes it)
  kCoincident = 1u << 5,           ///< a neighbour closer than min_distance: softened push
  kCapacityExceeded = 1u << 6,     ///< more neighbours/obstacles than the capacity: extra ignored
  kNonFiniteOutput = 1u << 7,      ///< the computed force was not finite; zero returned instead
  kInvalidArgument = 1u << 8,      ///< a parameter was out of range; nothing was changed
  // Robot node (node.hpp), per tick:
  kPeerRejected = 1u << 9,         ///< a message since the last tick was rejected (see Verdict)
  kLeaderOutlier = 1u << 10,       ///< a peer's leader copy was too far from ours to average in
  kAwaitingLeader = 1u << 11,      ///< joining: no leader copy heard yet, the robot holds still
  // Safety filter (safety.hpp), per step:
  kSafetyActive = 1u << 12,        ///< the filter changed the command (a barrier was binding)
  kSafetyInfeasible = 1u << 13,    ///< no command satisfied every barrier: the robot braked
};

using Status = std::uint32_t;

}  // namespace ringleader
