#pragma once
// What the agents of a distributed team send each other (docs/distributed.md):
// a camera measurement of the target and a plan (the poses along an agent's
// horizon). Both are fixed-size, trivially copyable structs of plain numbers,
// so publishing one copies bytes and allocates nothing, and the DDS transport
// maps them one to one onto its IDL types (dds/cotrack_msgs.idl; on the
// wire `sequence` is `sequence_number`, as `sequence` is an IDL keyword).

#include <array>
#include <cstdint>
#include <type_traits>

#include "cotrack/math/types.hpp"

namespace cotrack::distributed {

/// Index of an agent in the team, 0..team_size-1.
using AgentId = std::uint32_t;

/// Most horizon nodes a plan can carry (N + 1 for a horizon of N steps).
inline constexpr std::uint32_t kMaxPlanNodes = 64;

/// One agent's camera measurement of the target's position.
struct MeasurementMessage {
  AgentId sender = 0;
  std::uint32_t sequence = 0;      ///< per sender, +1 for every measurement published
  double stamp = 0.0;              ///< time the image was taken [s], team clock
  std::array<double, 3> z{};       ///< measured target position, world frame [m]
  std::array<double, 9> R{};       ///< covariance of z, row-major [m²]

  /// z as an Eigen vector.
  Vec3<double> position() const { return Vec3<double>(z[0], z[1], z[2]); }
  /// R as an Eigen matrix.
  Mat3<double> covariance() const {
    Mat3<double> M;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) M(r, c) = R[static_cast<std::size_t>(3 * r + c)];
    return M;
  }
  /// Sets z and R from Eigen values.
  void set(const Vec3<double>& z_in, const Mat3<double>& R_in) {
    for (int i = 0; i < 3; ++i) z[static_cast<std::size_t>(i)] = z_in(i);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R[static_cast<std::size_t>(3 * r + c)] = R_in(r, c);
  }
};

/// One node of a plan: the body's position and attitude.
struct PlanNode {
  std::array<double, 3> p{};            ///< position, world frame [m]
  std::array<double, 4> q{1, 0, 0, 0};  ///< attitude body→world, unit quaternion (w, x, y, z)
};

/// An agent's planned poses at its horizon nodes t_start + k·node_spacing,
/// k = 0..node_count-1: what the other agents need to predict its camera's
/// information and keep their distance.
struct PlanMessage {
  AgentId sender = 0;
  std::uint32_t sequence = 0;      ///< per sender, +1 for every plan published
  double start_stamp = 0.0;        ///< time of node 0 [s], team clock
  double node_spacing = 0.0;       ///< time between nodes [s], > 0
  std::uint32_t node_count = 0;    ///< nodes in use, 1..kMaxPlanNodes
  std::array<PlanNode, kMaxPlanNodes> nodes{};
};

static_assert(std::is_trivially_copyable_v<MeasurementMessage>);
static_assert(std::is_trivially_copyable_v<PlanMessage>);

}  // namespace cotrack::distributed
