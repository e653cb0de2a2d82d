// The README's "simulate your own team" snippet, compiled and run as a CTest
// (example_custom_team) so that it cannot drift from the API: a quadrotor and a
// tilted hexarotor track a target that starts walking after 5 s, the
// hexarotor's camera drops a fifth of its images, the quadrotor is pushed
// 0.5 m sideways at 12 s. The weights are those of the chapter-6 examples
// (common/tuning.hpp says why). Writes out/custom_team.csv (or the folder given
// as the first argument) and a final summary line; exits 1 unless some agent
// saw the target in more than 90 % of the control periods.
//
// Unlike the six experiments it uses the library directly, without the
// examples' facade (common/experiment.hpp), and the default RK4 plant.

#include <filesystem>

// --- README snippet begins ---
#include <cstdio>
#include <numbers>
#include <string>

#include <cotrack/cotrack.hpp>
#include <cotrack/sim/closed_loop.hpp>
#include <cotrack/sim/csv_writer.hpp>
using namespace cotrack;

int simulate(const std::string& csv_path) {
  Team<Multirotor<4>, Multirotor<6>> team(presets::thesis_quadrotor(), presets::tilted_hexarotor());
  for (Camera& c : team.cameras) c.fov_half_angle = 60 * std::numbers::pi / 180;

  sim::Scenario s;                                   // plain data: nothing is compiled per team
  s.duration = 20;                                   // [s]
  s.perception_start = 2;                            // hover first, then track
  s.target = sim::TargetTrajectory::piecewise_velocity(Vec3<double>::Zero(),
                                                       {{5.0, Vec3<double>(0.3, 0, 0)}});
  s.agents.resize(2);                                // team order; x, y references follow the agent
  s.agents[0].initial_position = {1.0, 0.4, 2.0};
  s.agents[1].initial_position = {-0.5, -0.9, 2.0};
  for (sim::AgentSetup& a : s.agents) {
    a.reference_position = {0, 0, 2};                // only z is used (HoldCurrentHorizontal)
    a.weights.position.z() = 30;
    a.weights.input = 1e-3;
  }
  s.agents[1].camera.dropout_probability = 0.2;
  s.disturbances.add({.time = 12, .agent = 0, .kind = sim::DisturbanceKind::PositionStep,
                      .vector = Vec3<double>(0.5, 0, 0)});

  NmpcSettings settings;                             // T = 1 s, N = 20, 50 ms period, tr P objective
  settings.perception_weight = 5e4;
  sim::ClosedLoop<decltype(team), ConstantPosition, ConstantVelocity> loop(
      team, ConstantPosition{.noise_scale = 1e-3},   // the NMPC's embedded target model
      ConstantVelocity{.noise_scale = 2e-3},         // the intermittent Kalman filter's
      s, settings);

  sim::CsvWriter csv;
  if (!csv.open(csv_path, {"t", "target_x", "target_y", "target_z", "est_x", "est_y", "est_z", "trP", "in_view"}))
    return 2;
  int seen = 0;
  const int periods = loop.run([&](const sim::StepRecord& r) {   // once per control period
    csv.add(r.time).add(r.target_position).add(r.estimate_position).add(r.trace_P);
    csv.add(double(r.agents_in_view())).end_row();
    seen += r.agents_in_view() > 0;
  });
  std::printf("summary: periods=%d visible_fraction=%.3f final_trP=%.3e\n", periods, double(seen) / periods,
              loop.filter().position_covariance().trace());
  return seen > 0.9 * periods ? 0 : 1;
}
// --- README snippet ends ---

int main(int argc, char** argv) {
  const std::filesystem::path out = argc > 1 ? argv[1] : "out";
  std::filesystem::create_directories(out);
  return simulate((out / "custom_team.csv").string());
}
