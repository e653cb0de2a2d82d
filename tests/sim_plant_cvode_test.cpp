// TeamPlant with CVODE against TeamPlant with fine RK4 on a two-agent manoeuvre
// (a quadrotor and a hexarotor with time-varying held rates, 2 s in 50 ms
// periods): the two plants agree to 1e-6 in every state, the attitudes stay
// unit, and a failed integration (non-finite state) leaves the state unchanged.
#include <cotrack/model/presets.hpp>
#include <cotrack/sim/cvode_agent_integrator.hpp>
#include <cotrack/sim/team_plant.hpp>

#include <cmath>

#include "check.hpp"

using namespace cotrack;
using namespace cotrack::sim;

using MixedTeam = Team<Multirotor<4>, Multirotor<6>>;
template class cotrack::sim::TeamPlant<MixedTeam, CvodeAgentIntegrator>;
template class cotrack::sim::CvodeAgentIntegrator<Multirotor<6>>;

int main() {
  MixedTeam team(presets::thesis_quadrotor(), presets::tilted_hexarotor());
  TeamPlant<MixedTeam, CvodeAgentIntegrator> cvode(team, {.cvode_rtol = 1e-10, .cvode_atol = 1e-12});
  TeamPlant<MixedTeam, Rk4AgentIntegrator> rk4(team, {.rk4_substeps = 50});
  auto xa = team.hover_state({Vec3<double>(0, 0, 2), Vec3<double>(1, 1, 2)});
  auto xb = xa;
  Vec<double, MixedTeam::nu> u;
  for (int k = 0; k < 40; ++k) {
    const double t = 0.05 * k;
    for (int i = 0; i < MixedTeam::nu; ++i) u(i) = 3.0 * std::sin(1.7 * t + 0.9 * i);
    CHECK(cvode.advance(xa, u, 0.05) == PlantStatus::Ok);
    CHECK(rk4.advance(xb, u, 0.05) == PlantStatus::Ok);
  }
  CHECK((xa - xb).cwiseAbs().maxCoeff() < 1e-6);
  CHECK((xa - team.hover_state({Vec3<double>(0, 0, 2), Vec3<double>(1, 1, 2)})).norm() > 0.1);  // it moved
  CHECK_NEAR(xa.segment<4>(Multirotor<4>::iq).norm(), 1.0, 1e-14);
  CHECK_NEAR(xa.segment<4>(MixedTeam::x_offset<1> + Multirotor<6>::iq).norm(), 1.0, 1e-14);

  auto bad = xa;
  bad(MixedTeam::x_offset<1>) = std::nan("");
  const auto before = bad;
  CHECK(cvode.advance(bad, u, 0.05) == PlantStatus::IntegrationFailed);
  CHECK(bad.segment<19>(MixedTeam::x_offset<1>).hasNaN());
  CHECK((bad.segment<17>(0) - before.segment<17>(0)).norm() > 0);  // the healthy agent still advanced
  return cotrack_test::report("sim_plant_cvode");
}
