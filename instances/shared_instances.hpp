#pragma once
// The TrackingNmpc instantiations that cotrack's own tests, examples and
// benchmarks share. Each one is compiled once, in instances/<name>.cpp, into a
// static library of its own (cotrack_instance_<name>, instances/CMakeLists.txt);
// a file that includes this header and links that library compiles none of the
// solver for these types, however many files use them.
//
// The same pattern serves a user who builds several files against one team
// (README, Build time): one .cpp with `template class cotrack::TrackingNmpc<...>;`
// and `extern template class cotrack::TrackingNmpc<...>;` wherever else it is used.

#include <cotrack/model/multirotor.hpp>
#include <cotrack/model/target.hpp>
#include <cotrack/ocp/team.hpp>
#include <cotrack/nmpc/tracking_nmpc.hpp>

namespace cotrack::instances {
using Quadrotor = Multirotor<4>;
using Hexarotor = Multirotor<6>;
/// One thesis-type quadrotor.
using OneQuadrotor = Team<Quadrotor>;
/// Two quadrotors.
using TwoQuadrotors = HomogeneousTeam<Quadrotor, 2>;
/// Four and eight quadrotors.
using FourQuadrotors = HomogeneousTeam<Quadrotor, 4>;
using EightQuadrotors = HomogeneousTeam<Quadrotor, 8>;
/// A quadrotor (agent 0) and a hexarotor (agent 1).
using QuadHex = Team<Quadrotor, Hexarotor>;
/// One hexarotor.
using OneHexarotor = Team<Hexarotor>;
}  // namespace cotrack::instances

// Tests and examples (cotrack_shared_instances; the quadrotor-hexarotor team with
// a constant-position target and the lone hexarotor are the examples' only).
extern template class cotrack::TrackingNmpc<cotrack::instances::OneQuadrotor, cotrack::ConstantPosition, 20>;
extern template class cotrack::TrackingNmpc<cotrack::instances::TwoQuadrotors, cotrack::ConstantPosition, 20>;
extern template class cotrack::TrackingNmpc<cotrack::instances::FourQuadrotors, cotrack::ConstantPosition, 20>;
extern template class cotrack::TrackingNmpc<cotrack::instances::EightQuadrotors, cotrack::ConstantPosition, 20>;
extern template class cotrack::TrackingNmpc<cotrack::instances::QuadHex, cotrack::ConstantPosition, 20>;
extern template class cotrack::TrackingNmpc<cotrack::instances::QuadHex, cotrack::ConstantVelocity, 20>;
extern template class cotrack::TrackingNmpc<cotrack::instances::OneHexarotor, cotrack::ConstantPosition, 20>;
// Benchmarks only (cotrack_bench_instances).
extern template class cotrack::TrackingNmpc<cotrack::instances::OneQuadrotor, cotrack::ConstantVelocity, 20>;
extern template class cotrack::TrackingNmpc<cotrack::instances::TwoQuadrotors, cotrack::ConstantVelocity, 20>;
extern template class cotrack::TrackingNmpc<cotrack::instances::TwoQuadrotors, cotrack::ConstantPosition, 10>;
extern template class cotrack::TrackingNmpc<cotrack::instances::TwoQuadrotors, cotrack::ConstantPosition, 40>;
