#pragma once
// The closed loop of thesis chapter 6 for any team: true agents (TeamPlant),
// their cameras (CameraSimulator), the intermittent Kalman filter that fuses
// what arrives, and the tracking NMPC running at its control period on the
// filter's estimate and extrapolation.
//
// One control period [t, t + τ) of step():
//   1. disturbances due at t act on the true state;
//   2. every camera images the target at t; delivered measurements are fused
//      (IntermittentKF::update, one per measurement);
//   3. references are set by each agent's ReferencePolicy; the filter is
//      extrapolated over the horizon (IntermittentKF::extrapolate<N>(h)) and its
//      means become the NMPC's target prediction, its covariance (the NMPC
//      target model's leading block) the NMPC's P0;
//   4. TrackingNmpc::step(x̃, P0) with x̃ the true state plus optional noise;
//   5. the rates u_0 are held over τ, in `camera_samples_per_period` sub-periods:
//      plant integration, filter prediction, and (except after the last) camera
//      images and fusion in between. With Scenario::saturate_rotor_forces (the
//      default) the applied rate is the one that reaches the force command
//      clip(γ + τ u_0, γ_min, γ_max), so the true rotor forces never leave their
//      bounds, as real motors cannot. StepRecord reports how far the plan's
//      first input u_0 (what the QP returned, before TrackingNmpc clips its
//      commands to the bounds) and γ + τ u_0 violate them: the clipped commands
//      never do, so only the plan shows whether the constraints held.
// τ is NmpcSettings::control_period (≤ 0: the shooting interval h = T / N).
//
// The filter's model (FilterTarget) may be richer than the NMPC's
// (NmpcTarget), as in the thesis (constant-acceleration IKF, constant-position
// embedded filter): NmpcTarget's state must be a leading block of FilterTarget's
// (true for ConstantPosition ⊂ ConstantVelocity ⊂ ConstantAcceleration).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "cotrack/estimate/intermittent_kf.hpp"
#include "cotrack/ocp/team.hpp"
#include "cotrack/sim/camera_simulator.hpp"
#include "cotrack/sim/random.hpp"
#include "cotrack/sim/scenario.hpp"
#include "cotrack/sim/step_record.hpp"
#include "cotrack/sim/team_plant.hpp"
#include "cotrack/nmpc/tracking_nmpc.hpp"

namespace cotrack::sim {

/// A closed-loop simulation of `scenario` for a team of type TeamT.
template <class TeamT, TargetMotionModel NmpcTarget, TargetMotionModel FilterTarget = NmpcTarget, int N = 20,
          template <class> class Integrator = Rk4AgentIntegrator>
class ClosedLoop {
 public:
  static_assert(NmpcTarget::dim <= FilterTarget::dim,
                "ClosedLoop: the NMPC's target model must be a leading block of the filter's");
  static_assert(TeamT::size <= kMaxRecordedAgents, "ClosedLoop: more agents than StepRecord can hold");
  using Nmpc = TrackingNmpc<TeamT, NmpcTarget, N>;
  using Filter = IntermittentKF<FilterTarget>;
  using Plant = TeamPlant<TeamT, Integrator>;
  using State = Vec<double, TeamT::nx>;
  using Input = Vec<double, TeamT::nu>;
  static constexpr int K = TeamT::size;

  /// Sets everything up (agents hovering at their start positions, the filter
  /// at the true target position plus a filter_initial_sigma error). Throws
  /// std::invalid_argument for an inconsistent scenario or invalid settings.
  ClosedLoop(const TeamT& team, const NmpcTarget& nmpc_target, const FilterTarget& filter_target, Scenario scenario,
             const NmpcSettings& settings);

  /// True once the scenario's duration has been simulated.
  bool done() const { return time_ >= scenario_.duration - 1e-9; }

  /// Simulates one control period (file comment) and describes it.
  const StepRecord& step();

  /// Steps until done(), calling observer(const StepRecord&) after each period;
  /// returns the number of periods.
  template <class F>
  int run(F&& observer) {
    int n = 0;
    while (!done()) {
      observer(step());
      ++n;
    }
    return n;
  }

  /// Simulated time t [s] (the start of the next period).
  double time() const { return time_; }
  /// Control period τ [s].
  double control_period() const { return tau_; }
  /// True stacked team state at time().
  const State& state() const { return x_; }
  /// The controller (references, weights and perception may be changed between steps).
  Nmpc& nmpc() { return nmpc_; }
  const Nmpc& nmpc() const { return nmpc_; }
  /// The intermittent Kalman filter.
  const Filter& filter() const { return filter_; }
  /// The scenario; agents' reference policies and positions may be changed between steps.
  Scenario& scenario() { return scenario_; }
  const Scenario& scenario() const { return scenario_; }
  /// The simulated team.
  const Plant& plant() const { return plant_; }

 private:
  static Scenario checked(Scenario s, const TeamT& team) {
    auto fail = [](const std::string& what) { throw std::invalid_argument("cotrack::sim::ClosedLoop: " + what); };
    if (static_cast<int>(s.agents.size()) != K)
      fail("scenario has " + std::to_string(s.agents.size()) + " agents, the team " + std::to_string(K));
    if (!(s.duration > 0) || !std::isfinite(s.duration)) fail("duration must be positive and finite");
    if (s.camera_samples_per_period < 1) fail("camera_samples_per_period must be >= 1");
    if (!(s.filter_initial_sigma > 0)) fail("filter_initial_sigma must be > 0");
    if (!(s.position_noise >= 0) || !(s.velocity_noise >= 0)) fail("state noise must be >= 0");
    for (const Camera& c : team.cameras)
      if (c.validate() != CameraStatus::ok) fail(std::string("camera: ") + to_string(c.validate()));
    for (const AgentSetup& a : s.agents)
      if (!a.initial_position.allFinite() || !(a.initial_attitude.norm() > 0.5) || !a.reference_position.allFinite())
        fail("agent set-up must be finite with a non-zero attitude");
    return s;
  }

  /// The team the NMPC plans with: the simulated team, with rate-matched cameras if asked.
  static TeamT nmpc_team(const TeamT& team, const Scenario& s, const NmpcSettings& settings) {
    TeamT t = team;
    if (s.match_information_rate) {
      const double tau = settings.control_period > 0 ? settings.control_period : settings.horizon / N;
      const double rate = s.camera_samples_per_period / tau;
      for (Camera& c : t.cameras) c = information_rate_camera(c, rate);
    }
    return t;
  }

  static typename Filter::State initial_mean(const Scenario& s) {
    RandomSource r(s.seed * 31 + 5);
    typename Filter::State x = Filter::State::Zero();
    const Vec3<double> p = s.target.position(0.0);
    for (int i = 0; i < 3; ++i) x(i) = p(i) + s.filter_initial_sigma * r.normal();
    return x;
  }

  static typename Filter::Covariance initial_covariance(const Scenario& s) {
    typename Filter::Covariance P = Filter::Covariance::Identity();
    P.template topLeftCorner<3, 3>() *= s.filter_initial_sigma * s.filter_initial_sigma;
    return P;
  }

  template <int I>
  static Vec3<double> position_of(const State& x) {
    using A = typename TeamT::template Agent<I>;
    return x.template segment<3>(TeamT::template x_offset<I> + A::ip);
  }
  template <int I>
  static Vec4<double> attitude_of(const State& x) {
    using A = typename TeamT::template Agent<I>;
    return x.template segment<4>(TeamT::template x_offset<I> + A::iq);
  }

  void fill_agents(StepRecord& r) const {
    const Vec3<double> target = scenario_.target.position(time_);
    r.target_position = target;
    r.target_velocity = scenario_.target.velocity(time_);
    TeamT::for_each_agent([&](auto I) {
      using A = typename TeamT::template Agent<I>;
      constexpr int off = TeamT::template x_offset<I>;
      AgentRecord& a = r.agent[static_cast<std::size_t>(I)];
      const auto& params = plant_.team().template agent<I>().params;
      const Camera& camera = plant_.team().cameras[static_cast<std::size_t>(I)];
      a.position = x_.template segment<3>(off + A::ip);
      a.attitude = x_.template segment<4>(off + A::iq);
      a.velocity = x_.template segment<3>(off + A::iv);
      a.angular_velocity = x_.template segment<3>(off + A::iw);
      a.forces = x_.template segment<A::nu>(off + A::ig);
      a.force_min = params.gamma_min;
      a.force_max = params.gamma_max;
      a.rate_min = params.rate_min;
      a.rate_max = params.rate_max;
      a.rates = RotorVector::Zero(A::nu);
      a.visibility = camera.visibility(a.position, a.attitude, target);
      const Vec3<double> ray = target - camera.center(a.position, a.attitude);
      a.ray = ray.norm() > 0 ? Vec3<double>(ray.normalized()) : Vec3<double>::Zero();
    });
  }

  void image_and_fuse(StepRecord& r) {
    const Vec3<double> target = scenario_.target.position(time_);
    TeamT::for_each_agent([&](auto I) {
      CameraSimulator& cam = cameras_[static_cast<std::size_t>(I)];
      const bool seen = cam.observe(time_, position_of<I>(x_), attitude_of<I>(x_), target);
      if (time_ <= r.time + 1e-12) r.agent[static_cast<std::size_t>(I)].in_view = seen;
      cam.deliver(time_, [&](const SimulatedMeasurement& m) {
        const KfStatus s = filter_.update(m.z, m.R);
        note(r, s);
        if (s != KfStatus::kOk) return;
        AgentRecord& a = r.agent[static_cast<std::size_t>(m.agent)];
        ++a.measurements;
        ++r.measurements;
        a.measurement = m.z;
        a.trace_R = m.R.trace();
      });
    });
  }

  void set_references(StepRecord& r) {
    TeamT::for_each_agent([&](auto I) {
      const AgentSetup& s = scenario_.agents[static_cast<std::size_t>(I)];
      AgentReference ref;
      ref.position = s.reference_position;
      if (s.reference_policy == ReferencePolicy::HoldCurrentHorizontal)
        ref.position.template head<2>() = position_of<I>(x_).template head<2>();
      ref.attitude = quat_normalized<double>(s.reference_attitude);
      nmpc_.set_reference(I, ref);
      r.agent[static_cast<std::size_t>(I)].reference_position = ref.position;
    });
  }

  State measured_state() {
    State x = x_;
    if (scenario_.position_noise > 0 || scenario_.velocity_noise > 0) {
      TeamT::for_each_agent([&](auto I) {
        using A = typename TeamT::template Agent<I>;
        constexpr int off = TeamT::template x_offset<I>;
        for (int i = 0; i < 3; ++i) {
          x(off + A::ip + i) += scenario_.position_noise * noise_.normal();
          x(off + A::iv + i) += scenario_.velocity_noise * noise_.normal();
        }
      });
    }
    return x;
  }

  /// The rates applied over the period for the NMPC's command `command`
  /// (saturating or not, file comment), and the bound violations of the
  /// unclipped input `planned`.
  Input applied_rates(StepRecord& r, const Input& command, const Input& planned) const {
    Input u = command;
    TeamT::for_each_agent([&](auto I) {
      using A = typename TeamT::template Agent<I>;
      constexpr int uo = TeamT::template u_offset<I>;
      const auto& p = plant_.team().template agent<I>().params;
      const Vec<double, A::nu> cmd = command.template segment<A::nu>(uo);
      const Vec<double, A::nu> gamma = x_.template segment<A::nu>(TeamT::template x_offset<I> + A::ig);
      const Vec<double, A::nu> target = gamma + tau_ * cmd;
      const Vec<double, A::nu> plan = planned.template segment<A::nu>(uo);
      const Vec<double, A::nu> plan_force = gamma + tau_ * plan;
      AgentRecord& a = r.agent[static_cast<std::size_t>(I)];
      a.rate_violation = std::max(0.0, std::max((plan - p.rate_max).maxCoeff(), (p.rate_min - plan).maxCoeff()));
      a.force_violation =
          std::max(0.0, std::max((plan_force - p.gamma_max).maxCoeff(), (p.gamma_min - plan_force).maxCoeff()));
      if (scenario_.saturate_rotor_forces) {
        const Vec<double, A::nu> reach = target.cwiseMax(p.gamma_min).cwiseMin(p.gamma_max);
        u.template segment<A::nu>(uo) = ((reach - gamma) / tau_).cwiseMax(p.rate_min).cwiseMin(p.rate_max);
      }
      a.rates = u.template segment<A::nu>(uo);
    });
    return u;
  }

  static void note(StepRecord& r, KfStatus s) {
    if (s != KfStatus::kOk && r.filter == KfStatus::kOk) r.filter = s;
  }

  Scenario scenario_;
  NmpcSettings settings_;
  Nmpc nmpc_;
  Filter filter_;
  Plant plant_;
  std::vector<CameraSimulator> cameras_;
  RandomSource noise_;
  State x_;
  double time_ = 0;
  double tau_ = 0;
  bool perception_on_ = true;
  StepRecord record_{};
};

// Defined outside the class so that they are not inline: with
// `extern template class ClosedLoop<...>;` a translation unit links an
// instantiation made elsewhere instead of compiling the loop again.

template <class TeamT, TargetMotionModel NmpcTarget, TargetMotionModel FilterTarget, int N,
          template <class> class Integrator>
ClosedLoop<TeamT, NmpcTarget, FilterTarget, N, Integrator>::ClosedLoop(const TeamT& team, const NmpcTarget& nmpc_target,
                                                                  const FilterTarget& filter_target, Scenario scenario,
                                                                  const NmpcSettings& settings)
    : scenario_(checked(std::move(scenario), team)),
      settings_(settings),
      nmpc_(nmpc_team(team, scenario_, settings), nmpc_target, settings),
      filter_(filter_target, initial_mean(scenario_), initial_covariance(scenario_)),
      plant_(team, scenario_.plant),
      noise_(scenario_.seed * 0x9E3779B97F4A7C15ULL + 7) {
  tau_ = settings.control_period > 0 ? settings.control_period : settings.horizon / N;
  for (int i = 0; i < K; ++i) {
    const AgentSetup& a = scenario_.agents[static_cast<std::size_t>(i)];
    cameras_.emplace_back(team.cameras[static_cast<std::size_t>(i)], i, a.camera,
                          scenario_.seed * 1000003ULL + static_cast<std::uint64_t>(i) + 1);
    if (!nmpc_.set_weights(i, a.weights))
      throw std::invalid_argument("cotrack::sim::ClosedLoop: invalid reference weights for agent " +
                                  std::to_string(i));
  }
  std::array<Vec3<double>, K> start;
  for (int i = 0; i < K; ++i) start[static_cast<std::size_t>(i)] = scenario_.agents[static_cast<std::size_t>(i)].initial_position;
  x_ = team.hover_state(start);
  TeamT::for_each_agent([&](auto I) {
    using A = typename TeamT::template Agent<I>;
    x_.template segment<4>(TeamT::template x_offset<I> + A::iq) =
        quat_normalized<double>(scenario_.agents[static_cast<std::size_t>(I)].initial_attitude);
  });
  perception_on_ = scenario_.perception_start <= 0;
  if (!perception_on_) nmpc_.set_perception(PerceptionObjective::None, settings.perception_weight);
}

template <class TeamT, TargetMotionModel NmpcTarget, TargetMotionModel FilterTarget, int N,
          template <class> class Integrator>
const StepRecord& ClosedLoop<TeamT, NmpcTarget, FilterTarget, N, Integrator>::step() {
  StepRecord& r = record_;
  r = StepRecord{};
  r.time = time_;
  r.agents = K;
  r.disturbances = scenario_.disturbances.due(time_ + 1e-9, [&](const Disturbance& d) { plant_.apply(d, x_); });
  fill_agents(r);
  image_and_fuse(r);

  if (!perception_on_ && time_ >= scenario_.perception_start - 1e-9) {
    nmpc_.set_perception(settings_.perception, settings_.perception_weight);
    perception_on_ = true;
  }
  r.perception_on = perception_on_;
  set_references(r);
  Mat<double, FilterTarget::dim, N + 1> means;
  filter_.template extrapolate<N>(nmpc_.interval(), means);
  nmpc_.set_target_prediction(means.template topRows<3>());
  const Mat<double, NmpcTarget::dim, NmpcTarget::dim> P0 =
      filter_.covariance().template topLeftCorner<NmpcTarget::dim, NmpcTarget::dim>();
  r.estimate_position = filter_.position();
  if constexpr (FilterTarget::dim >= 6) r.estimate_velocity = filter_.mean().template segment<3>(3);
  r.estimate_covariance = filter_.position_covariance();
  r.trace_P = r.estimate_covariance.trace();

  r.nmpc = nmpc_.step(measured_state(), P0);
  r.planned_trace_P = nmpc_.planned_covariance(1).template topLeftCorner<3, 3>().trace();
  r.planned_trace_P_end = nmpc_.planned_covariance(N).template topLeftCorner<3, 3>().trace();
  // The plan's u_0 for the violations (the fallbacks' inputs when there is no plan).
  const Input planned = r.nmpc.source == InputSource::Hover ? nmpc_.rate_command() : nmpc_.planned_inputs()[0];
  const Input u = applied_rates(r, nmpc_.rate_command(), planned);

  const int m = scenario_.camera_samples_per_period;
  const double dt = tau_ / m;
  for (int j = 0; j < m; ++j) {
    const PlantStatus ps = plant_.advance(x_, u, dt);
    if (ps != PlantStatus::Ok && r.plant == PlantStatus::Ok) r.plant = ps;
    time_ = r.time + (j + 1) * dt;
    note(r, filter_.predict(dt));
    if (j + 1 < m) image_and_fuse(r);
  }
  return r;
}

}  // namespace cotrack::sim
