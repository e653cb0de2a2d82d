#pragma once
// The campaign's closed loop for one team type. It is sim/closed_loop.hpp's
// loop with what ClosedLoop has no place for: a plant team whose parameters
// differ from the NMPC's (mass, inertia, rotor coefficients, rotor lag), a
// constant wind force, attitude noise, measurement outliers, and bad inputs
// fed to TrackingNmpc::step at drawn steps. It is built from sim/'s parts
// (TeamPlant, CameraSimulator, RandomSource) and estimate/'s IntermittentKF, so
// the NMPC is the only large instantiation, and that one is compiled in
// instances/. Included only by mission_<team>.cpp.
//
// One control period [t, t + τ):
//   1. every camera images the target at t (hard field of view, dropouts;
//      latency queues the measurement); the measurements due by t are fused,
//      a drawn share of them displaced by 0.5-2 m (outliers);
//   2. the fed-back state is the true one plus position, velocity and attitude
//      noise; the references follow it horizontally (the thesis's freed
//      references) at the drawn height;
//   3. the filter's extrapolation is the NMPC's target prediction, its position
//      covariance P0; a drawn bad input replaces one of the three;
//   4. TrackingNmpc::step; the command is checked (finite, within the NMPC's
//      rate and force bounds), then applied: each rotor's force set-point ramps
//      from its force at t to the force command, the plant's rotor follows it
//      with its first-order lag (none in the NMPC's model) and its own thrust
//      and drag coefficients, within the rate bounds, over five sub-steps with
//      the wind's impulse added at each and queued measurements fused when due.

#include <time.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <cotrack/estimate/disturbance_observer.hpp>
#include <cotrack/estimate/intermittent_kf.hpp>
#include <cotrack/model/presets.hpp>
#include <cotrack/model/target.hpp>
#include <cotrack/sim/camera_simulator.hpp>
#include <cotrack/sim/random.hpp>
#include <cotrack/sim/team_plant.hpp>
#include <cotrack/solve/qp_io.hpp>

#include "mission.hpp"
#include "shared_instances.hpp"
#include "tuning.hpp"

namespace cotrack_campaign::detail {

inline constexpr int kIntervals = 20;   ///< N of the shared NMPC instances
inline constexpr int kSubSteps = 5;     ///< plant sub-steps per control period (RK4 with 2 steps each)
/// noise_scale of the filter's constant-velocity model: velocity noise 0.2 m²/s³,
/// enough to follow a 2 m/s dash within about a second.
inline constexpr double kFilterNoise = 0.02;

/// CPU time of the calling thread [µs]. The campaign times the NMPC step in CPU
/// time, not wall time: on a shared, overloaded machine the wall time also
/// counts the time the other processes held the core.
inline double thread_cpu_us() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e6 + static_cast<double>(ts.tv_nsec) * 1e-3;
}

/// The plant's version of a model agent: mass, inertia and rotor coefficients
/// scaled as drawn. A rotor's thrust scale multiplies its allocation column
/// (force and moment alike); the drag scale multiplies the reaction-torque part
/// of G_t, the component along the rotor axis (the arm moment r × z is normal to it).
template <class A>
A perturbed(const A& model, const AgentDraw& d) {
  auto p = model.params;
  p.mass *= d.mass_scale;
  const cotrack::Vec3<double> s = d.inertia_scale.cwiseSqrt();
  p.inertia = (s.asDiagonal() * p.inertia * s.asDiagonal()).eval();
  for (int i = 0; i < A::nu; ++i) {
    const cotrack::Vec3<double> z = p.allocation.G_f.col(i);
    const cotrack::Vec3<double> t = p.allocation.G_t.col(i);
    const double f = d.thrust_scale[static_cast<std::size_t>(i)];
    p.allocation.G_f.col(i) = f * z;
    p.allocation.G_t.col(i) = f * (t + (d.drag_scale - 1.0) * t.dot(z) * z);
  }
  A a(p);
  if (a.status() != cotrack::MultirotorStatus::ok)
    throw std::invalid_argument(std::string("perturbed agent: ") + to_string(a.status()));
  return a;
}

/// Flies `spec` with `team` as the NMPC's model (MissionSpec: the plant differs).
template <class TeamT>
MissionResult fly(TeamT team, const MissionSpec& spec) {
  using namespace cotrack;
  using Nmpc = TrackingNmpc<TeamT, ConstantPosition, kIntervals>;
  using Filter = IntermittentKF<ConstantVelocity>;
  using State = typename Nmpc::State;
  using Input = typename Nmpc::Input;
  constexpr int K = TeamT::size;
  if (static_cast<int>(spec.agents.size()) != K) throw std::invalid_argument("fly: one AgentDraw per agent expected");

  MissionResult res;
  res.index = spec.index;
  res.seed = spec.seed;
  res.team = spec.team;

  // The real cameras; the NMPC plans with rate-matched copies (one image per period).
  for (Camera& c : team.cameras) c = cotrack_examples::pinhole_camera();
  NmpcSettings settings = cotrack_examples::nmpc_settings(K);
  settings.distance_constraints.enabled = true;
  settings.distance_constraints.back_off = spec.distance_back_off;
  settings.distance_constraints.closing_back_off = spec.distance_closing_back_off;
  settings.max_obstacles = 2;
  const double tau = settings.horizon / kIntervals;
  TeamT nmpc_team = team;
  for (Camera& c : nmpc_team.cameras) c = sim::information_rate_camera(c, 1.0 / tau);
  Nmpc nmpc(nmpc_team, ConstantPosition{.noise_scale = cotrack_examples::kTargetNoise}, settings);
  nmpc.set_perception(PerceptionObjective::None, settings.perception_weight);
  if (!nmpc.set_obstacles(spec.obstacles.data(), static_cast<int>(spec.obstacles.size())))
    throw std::invalid_argument("fly: obstacles rejected");
  for (int i = 0; i < K; ++i)
    if (!nmpc.set_weights(i, cotrack_examples::reference_weights())) throw std::invalid_argument("fly: weights");

  TeamT plant_team = team;
  TeamT::for_each_agent([&](auto I) {
    plant_team.template agent<I>() = perturbed(team.template agent<I>(), spec.agents[static_cast<std::size_t>(I)]);
  });
  sim::TeamPlant<TeamT> plant(plant_team, sim::PlantSettings{.rk4_substeps = 2});

  sim::RandomSource noise(spec.seed * 0x2545F4914F6CDD1DULL + static_cast<std::uint64_t>(spec.index) * 7919 + 3);
  std::vector<sim::CameraSimulator> cameras;
  for (int i = 0; i < K; ++i) {
    const AgentDraw& a = spec.agents[static_cast<std::size_t>(i)];
    cameras.emplace_back(team.cameras[static_cast<std::size_t>(i)], i,
                         sim::CameraImperfections{.dropout_probability = a.dropout, .latency = a.latency},
                         static_cast<std::uint64_t>(noise.uniform() * 9.0e15) + 1);
  }
  typename Filter::State x_hat = Filter::State::Zero();
  x_hat.template head<3>() = spec.target.position(0.0) + 0.1 * Vec3<double>(noise.normal(), noise.normal(), noise.normal());
  typename Filter::Covariance P_hat = Filter::Covariance::Identity();
  P_hat.template topLeftCorner<3, 3>() *= 0.01;
  Filter filter(ConstantVelocity{.noise_scale = kFilterNoise}, x_hat, P_hat);

  std::array<Vec3<double>, K> starts;
  for (int i = 0; i < K; ++i) starts[static_cast<std::size_t>(i)] = spec.agents[static_cast<std::size_t>(i)].start;
  State x = team.hover_state(starts);

  std::vector<SphereObstacle> checked_obstacles = spec.obstacles;
  if (spec.fault == TestFault::DistanceViolation) checked_obstacles.push_back({spec.agents[0].start, 0.0});
  const double d_agents = settings.distance_constraints.agent_distance;
  const double margin = settings.distance_constraints.obstacle_margin;
  res.d_min_agents = d_agents;
  const int steps = static_cast<int>(std::lround(spec.duration / tau));
  std::vector<float> trP, step_us;
  trP.reserve(static_cast<std::size_t>(steps));
  step_us.reserve(static_cast<std::size_t>(steps));
  double err2 = 0;
  int visible = 0, tracked_steps = 0;
  bool seen_once = false, lost = false, perception_on = false;
  double lost_at = 0;
  std::size_t next_injection = 0;
  // Offset-free MPC (MissionSpec::observer_time_constant): fed the state and
  // rates of the previous step and the state of this one.
  const bool observe = spec.observer_time_constant > 0;
  DisturbanceObserver<TeamT> observer(
      nmpc.team(), DisturbanceObserverSettings{.time_constant = observe ? spec.observer_time_constant : 1.0});
  State x_meas_prev = State::Constant(std::numeric_limits<double>::quiet_NaN());
  Input u_prev = Input::Zero();
  int dumped_capped = 0, dumped_failed = 0;  // QPs written to spec.dump_qp_dir

  auto fuse_due = [&](double t) {
    for (sim::CameraSimulator& cam : cameras)
      cam.deliver(t, [&](const sim::SimulatedMeasurement& m) {
        Vec3<double> z = m.z;
        if (noise.uniform() < spec.outlier_probability) {
          Vec3<double> dir(noise.normal(), noise.normal(), noise.normal());
          z += (0.5 + 1.5 * noise.uniform()) * dir.normalized();
        }
        filter.update(z, m.R);
      });
  };
  auto record_regain = [&](float seconds) {
    if (res.losses_recorded < kMaxLossesRecorded) res.regain_s[static_cast<std::size_t>(res.losses_recorded++)] = seconds;
  };

  for (int k = 0; k < steps; ++k) {
    const double t = k * tau;
    const Vec3<double> target = spec.target.position(t);

    // 1. Images at t, fusion of what is due.
    bool any_in_view = false;
    TeamT::for_each_agent([&](auto I) {
      using A = typename TeamT::template Agent<I>;
      constexpr int off = TeamT::template x_offset<I>;
      const Vec3<double> p = x.template segment<3>(off + A::ip);
      const Vec4<double> q = x.template segment<4>(off + A::iq);
      any_in_view = cameras[static_cast<std::size_t>(I)].observe(t, p, q, target) || any_in_view;
    });
    fuse_due(t);
    if (!perception_on && t >= spec.perception_start - 1e-9) {
      nmpc.set_perception(settings.perception, settings.perception_weight);
      perception_on = true;
    }
    if (any_in_view && !seen_once) seen_once = true;
    if (seen_once && !lost && !any_in_view) {
      lost = true;
      lost_at = t;
      ++res.lost_events;
    } else if (lost && any_in_view) {
      lost = false;
      const double regain = t - lost_at;
      record_regain(static_cast<float>(regain));
      res.max_regain_s = std::max(res.max_regain_s, regain);
      if (regain <= 3.0 + 1e-9) ++res.regained_within_3s;
    }
    if (perception_on) {
      trP.push_back(static_cast<float>(filter.position_covariance().trace()));
      err2 += (filter.position() - target).squaredNorm();
      ++tracked_steps;
      visible += any_in_view ? 1 : 0;
    }

    // 2. Fed-back state and references.
    State x_meas = x;
    TeamT::for_each_agent([&](auto I) {
      using A = typename TeamT::template Agent<I>;
      constexpr int off = TeamT::template x_offset<I>;
      for (int i = 0; i < 3; ++i) {
        x_meas(off + A::ip + i) += spec.position_noise * noise.normal();
        x_meas(off + A::iv + i) += spec.velocity_noise * noise.normal();
      }
      const Vec3<double> tilt(spec.attitude_noise * noise.normal(), spec.attitude_noise * noise.normal(),
                              spec.attitude_noise * noise.normal());
      x_meas.template segment<4>(off + A::iq) =
          quat_normalized<double>(quat_multiply<double>(x.template segment<4>(off + A::iq), quat_exp<double>(0.5 * tilt)));
      AgentReference ref;
      ref.position = x_meas.template segment<3>(off + A::ip);
      ref.position.z() = spec.agents[static_cast<std::size_t>(I)].height_reference;
      nmpc.set_reference(I, ref);
    });

    // 3. Target prediction and covariance, and the drawn bad input.
    Mat<double, Filter::dim, kIntervals + 1> means;
    filter.template extrapolate<kIntervals>(nmpc.interval(), means);
    typename Nmpc::TargetPrediction prediction = means.template topRows<3>();
    Mat3<double> P0 = filter.covariance().template topLeftCorner<3, 3>();
    bool injected = false;
    NmpcStatus expected = NmpcStatus::Ok;
    while (next_injection < spec.injections.size() && spec.injections[next_injection].first <= k) {
      if (spec.injections[next_injection].first == k) {
        injected = true;
        switch (spec.injections[next_injection].second) {
          case Injection::NanState: {
            const int i = static_cast<int>(noise.uniform() * TeamT::nx) % TeamT::nx;
            if (spec.fault != TestFault::UnansweredInput) x_meas(i) = std::numeric_limits<double>::quiet_NaN();
            expected = NmpcStatus::InvalidState;
            break;
          }
          case Injection::IndefiniteCovariance:
            P0(2, 2) = -P0(2, 2) - 1e-6;
            expected = NmpcStatus::InvalidCovariance;
            break;
          case Injection::NanTarget:
            prediction(static_cast<int>(noise.uniform() * 3) % 3, kIntervals / 2) = std::numeric_limits<double>::quiet_NaN();
            expected = NmpcStatus::InvalidTarget;
            break;
        }
      }
      ++next_injection;
    }
    nmpc.set_target_prediction(prediction);

    // 4. The control step and its command (a rejected state updates no estimate).
    const double cpu0 = thread_cpu_us();
    if (observe && observer.update(x_meas_prev, u_prev, x_meas, tau)) observer.apply_to(nmpc);
    const NmpcResult r = nmpc.step(x_meas, P0);
    step_us.push_back(static_cast<float>(thread_cpu_us() - cpu0));
    ++res.statuses[static_cast<std::size_t>(std::clamp(static_cast<int>(r.status), 0, kStatusKinds - 1))];
    if (r.status == NmpcStatus::QpFailed) {
      if (r.qp_status == QpStatus::Infeasible) ++res.qp_failed_infeasible;
      else if (r.qp_status == QpStatus::NumericalFailure) ++res.qp_failed_numerical;
      else ++res.qp_failed_other;
    }
    const bool capped = r.status == NmpcStatus::QpIterationLimit;
    int& dumped = capped ? dumped_capped : dumped_failed;
    if (!spec.dump_qp_dir.empty() && dumped < kMaxQpDumps && (capped || r.status == NmpcStatus::QpFailed)) {
      const QpProblem qp{nmpc.qp_hessian(),         nmpc.qp_gradient(),         nmpc.qp_constraints(),
                         nmpc.qp_lower_bounds(),    nmpc.qp_upper_bounds(),     nmpc.qp_row_lower_bounds(),
                         nmpc.qp_row_upper_bounds()};
      const std::string path = spec.dump_qp_dir + "/m" + std::to_string(spec.index) + "_k" + std::to_string(k) + "_" +
                               to_string(r.status) + "_" + to_string(r.qp_status) + ".qp";
      if (write_qp_file(path, qp).ok()) ++dumped;
    }
    res.max_plan_distance_slack = std::max(res.max_plan_distance_slack, r.distance_violation);
    res.distance_relaxed_steps += r.distance_relaxed ? 1 : 0;
    res.distance_dropped_steps += r.distance_dropped ? 1 : 0;
    res.plan_resets += r.plan_reset ? 1 : 0;
    if (injected) {
      ++res.injections;
      if (r.status != expected) ++res.injections_unanswered;
    }
    Input u_cmd = nmpc.rate_command();
    Input f_cmd = nmpc.force_command();
    x_meas_prev = x_meas;
    u_prev = u_cmd;
    if (spec.fault == TestFault::NonfiniteCommand) u_cmd(0) = std::numeric_limits<double>::quiet_NaN();
    if (spec.fault == TestFault::BoundViolation) f_cmd(0) = nmpc.team().template agent<0>().params.gamma_max(0) + 1.0;
    const bool finite = u_cmd.allFinite() && f_cmd.allFinite();
    if (!finite) ++res.nonfinite_commands;
    const Input planned = r.source == InputSource::Hover ? u_cmd : nmpc.planned_inputs()[0];
    bool out_of_bounds = false;
    TeamT::for_each_agent([&](auto I) {
      using A = typename TeamT::template Agent<I>;
      constexpr int uo = TeamT::template u_offset<I>;
      const auto& p = nmpc.team().template agent<I>().params;
      const Vec<double, A::nu> u = u_cmd.template segment<A::nu>(uo);
      const Vec<double, A::nu> f = f_cmd.template segment<A::nu>(uo);
      // Written so that a NaN counts as out of bounds too.
      for (int i = 0; i < A::nu; ++i)
        if (!(u(i) >= p.rate_min(i) - 1e-9 && u(i) <= p.rate_max(i) + 1e-9 && f(i) >= p.gamma_min(i) - 1e-9 &&
              f(i) <= p.gamma_max(i) + 1e-9))
          out_of_bounds = true;
      const Vec<double, A::nu> plan = planned.template segment<A::nu>(uo);
      const Vec<double, A::nu> gamma = x.template segment<A::nu>(TeamT::template x_offset<I> + A::ig);
      const Vec<double, A::nu> plan_force = gamma + tau * plan;
      res.max_plan_rate_violation =
          std::max({res.max_plan_rate_violation, (plan - p.rate_max).maxCoeff(), (p.rate_min - plan).maxCoeff()});
      res.max_plan_force_violation = std::max(
          {res.max_plan_force_violation, (plan_force - p.gamma_max).maxCoeff(), (p.gamma_min - plan_force).maxCoeff()});
    });
    if (out_of_bounds) ++res.bound_violations;

    // Applied: each rotor's set-point ramps to the force command; the rotor lags it.
    const State x_start = x;
    const double dt = tau / kSubSteps;
    for (int j = 0; j < kSubSteps && finite; ++j) {
      Input u_applied;
      TeamT::for_each_agent([&](auto I) {
        using A = typename TeamT::template Agent<I>;
        constexpr int uo = TeamT::template u_offset<I>;
        constexpr int go = TeamT::template x_offset<I> + A::ig;
        const auto& p = plant.team().template agent<I>().params;
        const AgentDraw& d = spec.agents[static_cast<std::size_t>(I)];
        const Vec<double, A::nu> g0 = x_start.template segment<A::nu>(go);
        const Vec<double, A::nu> set_point =
            g0 + (f_cmd.template segment<A::nu>(uo) - g0) * (static_cast<double>(j + 1) / kSubSteps);
        const Vec<double, A::nu> g = x.template segment<A::nu>(go);
        u_applied.template segment<A::nu>(uo) =
            ((set_point - g) / (d.rotor_time_constant + dt)).cwiseMax(p.rate_min).cwiseMin(p.rate_max);
        plant.apply(sim::Disturbance{.time = t, .agent = I, .kind = sim::DisturbanceKind::ForceImpulse,
                                     .vector = spec.wind * dt},
                    x);
      });
      if (plant.advance(x, u_applied, dt) != sim::PlantStatus::Ok) ++res.plant_failures;
      filter.predict(dt);
      fuse_due(t + (j + 1) * dt);
    }
    ++res.steps;

    // Distances of the true agents at the end of the period.
    std::array<Vec3<double>, K> pos;
    TeamT::for_each_agent([&](auto I) {
      using A = typename TeamT::template Agent<I>;
      pos[static_cast<std::size_t>(I)] = x.template segment<3>(TeamT::template x_offset<I> + A::ip);
    });
    double worst = 0;
    for (int i = 0; i < K; ++i) {
      for (int j = i + 1; j < K; ++j) {
        const double d = (pos[static_cast<std::size_t>(i)] - pos[static_cast<std::size_t>(j)]).norm();
        res.min_agent_distance = std::min(res.min_agent_distance, d);
        worst = std::max(worst, d_agents - d);
      }
      for (const SphereObstacle& o : checked_obstacles) {
        const double c = (pos[static_cast<std::size_t>(i)] - o.center).norm() - (o.radius + margin);
        res.min_obstacle_clearance = std::min(res.min_obstacle_clearance, c);
        worst = std::max(worst, -c);
      }
    }
    if (worst > 0) {
      ++res.distance_violation_steps;
      res.max_distance_violation = std::max(res.max_distance_violation, worst);
    }
    if (!x.allFinite() || res.plant_failures > 0) break;  // nothing left to fly
  }
  if (lost) {
    if (spec.duration - lost_at >= 3.0) {
      record_regain(-1.0f);
    } else {
      ++res.censored_losses;
    }
  }

  res.visible_fraction = tracked_steps > 0 ? static_cast<double>(visible) / tracked_steps : 0;
  res.rms_estimate_error = tracked_steps > 0 ? std::sqrt(err2 / tracked_steps) : 0;
  res.trP_p50 = nearest_rank_percentile(trP, 50);
  res.trP_p90 = nearest_rank_percentile(trP, 90);
  res.trP_max = nearest_rank_percentile(trP, 100);
  res.step_us_p50 = nearest_rank_percentile(step_us, 50);
  res.step_us_p99 = nearest_rank_percentile(step_us, 99);
  res.step_us_max = nearest_rank_percentile(step_us, 100);
  return res;
}

}  // namespace cotrack_campaign::detail
