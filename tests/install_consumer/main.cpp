// A downstream program that sees cotrack only through its installed package:
// it instantiates the tracking NMPC for one quadrotor (header-only, as a user's
// controller does) and flies five control steps at hover over a static target.
#include <cotrack/cotrack.hpp>

#include <cmath>
#include <cstdio>

int main() {
  using namespace cotrack;
  using Solo = Team<Multirotor<4>>;
  const Multirotor<4> quad = presets::thesis_quadrotor();
  TrackingNmpc<Solo, ConstantPosition, 20> nmpc(Solo(quad), ConstantPosition{}, NmpcSettings{});
  if (nmpc.set_static_target(Vec3<double>(0.2, 0.0, 0.0)) != NmpcStatus::Ok) return 1;
  Vec<double, 17> x = quad.hover_state(Vec3<double>(0.0, 0.0, 2.0));
  const Mat3<double> P0 = Mat3<double>::Identity() * 1e-2;
  int ok = 0;
  for (int i = 0; i < 5; ++i) {
    const NmpcResult r = nmpc.step(x, P0);
    const auto& force = nmpc.force_command();
    const bool within = (force.array() >= quad.params.gamma_min.array()).all() &&
                        (force.array() <= quad.params.gamma_max.array()).all();
    ok += r.status == NmpcStatus::Ok && r.source == InputSource::Plan && within;
    x = nmpc.planned_states()[1];
  }
  std::printf("installed cotrack %s: %d of 5 NMPC steps solved, forces within bounds\n", COTRACK_VERSION_STRING, ok);
  return ok == 5 ? 0 : 1;
}
