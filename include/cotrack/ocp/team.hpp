#pragma once
// A compile-time team of (possibly different) tracking agents, each with its own
// parameters and camera, stacked into one state and input vector with constexpr
// block offsets.

#include <array>
#include <concepts>
#include <tuple>
#include <utility>

#include "cotrack/model/camera.hpp"
#include "cotrack/model/concepts.hpp"

namespace cotrack {

/// What the tracking NMPC needs of an agent model beyond DynamicModel: hand-written
/// Jacobians, the offsets of position p (world), attitude q (body to world),
/// velocity v (world), body rate ω and actuator forces γ in its state, γ̇ = u with
/// box bounds on γ and u, and a hover state. `Multirotor<NR>` satisfies it.
template <class A>
concept TrackingAgent = AnalyticallyLinearizable<A> &&
    requires(const A& a, const Vec<double, A::nx>& x, const Vec3<double>& position) {
  { A::ip } -> std::convertible_to<int>;
  { A::iq } -> std::convertible_to<int>;
  { A::iv } -> std::convertible_to<int>;
  { A::iw } -> std::convertible_to<int>;
  { A::ig } -> std::convertible_to<int>;
  { a.params.gamma_min } -> std::convertible_to<Vec<double, A::nu>>;
  { a.params.gamma_max } -> std::convertible_to<Vec<double, A::nu>>;
  { a.params.rate_min } -> std::convertible_to<Vec<double, A::nu>>;
  { a.params.rate_max } -> std::convertible_to<Vec<double, A::nu>>;
  { a.hover_forces() } -> std::convertible_to<Vec<double, A::nu>>;
  { a.hover_state(position) } -> std::convertible_to<Vec<double, A::nx>>;
};

namespace detail {
template <std::size_t K>
constexpr std::array<int, K> exclusive_prefix_sum(const std::array<int, K>& sizes) {
  std::array<int, K> offsets{};
  int sum = 0;
  for (std::size_t i = 0; i < K; ++i) {
    offsets[i] = sum;
    sum += sizes[i];
  }
  return offsets;
}
}  // namespace detail

/// Team<A1, A2, ...>: agents held by value (agent i has type Agent<i>), one Camera
/// each. Agent i's state is x.segment<Agent<i>::nx>(x_offset<i>) of the stacked
/// team state, its input u.segment<Agent<i>::nu>(u_offset<i>).
template <class... Agents>
class Team {
  // Checked one requirement at a time so that the first error names what is missing.
  static_assert(sizeof...(Agents) > 0, "cotrack::Team needs at least one agent");
  static_assert((DynamicModel<Agents> && ...),
                "cotrack::Team: every agent needs a dynamics function: static constexpr int nx, nu and "
                "template <class S> Vec<S, nx> dynamics(const Vec<S, nx>&, const Vec<S, nu>&) const "
                "(concept cotrack::DynamicModel)");
  static_assert((AnalyticallyLinearizable<Agents> && ...),
                "cotrack::Team: every agent needs Linearization<nx, nu> linearize(x, u) const "
                "(concept cotrack::AnalyticallyLinearizable)");
  static_assert((TrackingAgent<Agents> && ...),
                "cotrack::Team: every agent needs state offsets ip, iq, iv, iw, ig, params.gamma_min/max and "
                "rate_min/max, hover_forces() and hover_state(p) (concept cotrack::TrackingAgent)");

 public:

  static constexpr int size = static_cast<int>(sizeof...(Agents));
  static constexpr int nx = (Agents::nx + ...);
  static constexpr int nu = (Agents::nu + ...);

  template <int I>
  using Agent = std::tuple_element_t<I, std::tuple<Agents...>>;

  static constexpr std::array<int, sizeof...(Agents)> nx_each{Agents::nx...};
  static constexpr std::array<int, sizeof...(Agents)> nu_each{Agents::nu...};
  static constexpr std::array<int, sizeof...(Agents)> x_offsets = detail::exclusive_prefix_sum(nx_each);
  static constexpr std::array<int, sizeof...(Agents)> u_offsets = detail::exclusive_prefix_sum(nu_each);
  template <int I>
  static constexpr int x_offset = x_offsets[I];
  template <int I>
  static constexpr int u_offset = u_offsets[I];

  /// The agents, in order; each camera defaults to Camera{}, looking straight down.
  explicit Team(Agents... agents) : agents_(std::move(agents)...) {}

  template <int I>
  Agent<I>& agent() { return std::get<I>(agents_); }
  template <int I>
  const Agent<I>& agent() const { return std::get<I>(agents_); }

  /// Per-agent cameras (body-fixed), indexed like the agents.
  std::array<Camera, sizeof...(Agents)> cameras{};

  /// Calls f(std::integral_constant<int, I>{}) for I = 0 .. size-1, in order.
  template <class F>
  static constexpr void for_each_agent(F&& f) {
    [&]<int... I>(std::integer_sequence<int, I...>) {
      (f(std::integral_constant<int, I>{}), ...);
    }(std::make_integer_sequence<int, size>{});
  }

  /// Stacked hover state: agent i hovering, level and at rest, at positions[i].
  Vec<double, nx> hover_state(const std::array<Vec3<double>, sizeof...(Agents)>& positions) const {
    Vec<double, nx> x;
    for_each_agent([&](auto I) {
      x.template segment<Agent<I>::nx>(x_offset<I>) = agent<I>().hover_state(positions[I]);
    });
    return x;
  }

 private:
  std::tuple<Agents...> agents_;
};

namespace detail {
template <class A, int>
using Repeat = A;
template <class A, int... I>
Team<Repeat<A, I>...> homogeneous_team(std::integer_sequence<int, I...>);
}  // namespace detail

/// K agents of one model type (each still has its own parameters and camera).
template <class A, int K>
using HomogeneousTeam = decltype(detail::homogeneous_team<A>(std::make_integer_sequence<int, K>{}));

}  // namespace cotrack
