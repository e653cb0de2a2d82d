#pragma once
// Template part of the examples' facade: builds ClosedLoop for one team type
// with the experiment's filter model and plant, and runs it. Included only by
// experiment_<team>.cpp; the team's NMPC itself is compiled in instances/.

#include <stdexcept>

#include <cotrack/model/target.hpp>
#include <cotrack/sim/closed_loop.hpp>
#ifdef COTRACK_HAS_SUNDIALS
#include <cotrack/sim/cvode_agent_integrator.hpp>
#endif

#include "experiment.hpp"
#include "shared_instances.hpp"

namespace cotrack_examples::detail {

/// The examples' NMPC has N = 20 shooting intervals (the thesis's) and embeds a
/// constant-position target model (section 4.4).
inline constexpr int kIntervals = 20;

template <class TeamT, class FilterT, template <class> class Integrator>
void run_closed_loop(const TeamT& team, const FilterT& filter, const Experiment& e, const Observer& observer) {
  cotrack::sim::ClosedLoop<TeamT, cotrack::ConstantPosition, FilterT, kIntervals, Integrator> loop(
      team, cotrack::ConstantPosition{.noise_scale = e.nmpc_target_noise}, filter, e.scenario, e.nmpc);
  loop.run([&](const cotrack::sim::StepRecord& r) { observer(r); });
}

template <class TeamT, template <class> class Integrator>
void run_with_filter(const TeamT& team, const Experiment& e, const Observer& observer) {
  if (e.filter == FilterModel::ConstantVelocity)
    run_closed_loop<TeamT, cotrack::ConstantVelocity, Integrator>(
        team, cotrack::ConstantVelocity{.noise_scale = e.filter_noise}, e, observer);
  else
    run_closed_loop<TeamT, cotrack::ConstantPosition, Integrator>(
        team, cotrack::ConstantPosition{.noise_scale = e.filter_noise}, e, observer);
}

/// Runs `e` for `team` (cameras from e.cameras if given); returns the plant's name.
template <class TeamT>
const char* run_team(TeamT team, const Experiment& e, const Observer& observer) {
  if (!e.cameras.empty()) {
    if (static_cast<int>(e.cameras.size()) != TeamT::size)
      throw std::invalid_argument("cotrack_examples::run: one camera per agent expected");
    for (int i = 0; i < TeamT::size; ++i) team.cameras[static_cast<std::size_t>(i)] = e.cameras[static_cast<std::size_t>(i)];
  }
#ifdef COTRACK_HAS_SUNDIALS
  if (e.plant == PlantKind::Cvode) {
    run_with_filter<TeamT, cotrack::sim::CvodeAgentIntegrator>(team, e, observer);
    return "cvode";
  }
#endif
  run_with_filter<TeamT, cotrack::sim::Rk4AgentIntegrator>(team, e, observer);
  return "rk4";
}

}  // namespace cotrack_examples::detail
