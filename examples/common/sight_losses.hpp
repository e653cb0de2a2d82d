#pragma once
// Losses of sight of the target and the times to regain it, per agent, as
// track_moving and track_random count them. An agent loses the target when it
// goes from in view to out of view (AgentRecord::in_view, the hard cone) at or
// after `from` (the perception start); every agent counts as in view just
// before `from`, so one that does not see the target then has lost it. The
// loss is regained at the first later period in which that agent sees the
// target again; a loss still open at the end is never regained.

#include <algorithm>
#include <cstddef>
#include <vector>

#include <cotrack/sim/step_record.hpp>

namespace cotrack_examples {

/// Counts every agent's losses of sight and their regain times over a run.
class SightLosses {
 public:
  /// One loss of sight.
  struct Loss {
    int agent = 0;
    double lost_at = 0;     ///< first period out of view [s]
    double regain_s = -1;   ///< time until that agent saw the target again [s]; < 0: not regained
  };

  /// Counts the losses of `agents` agents from time `from` [s] on.
  SightLosses(int agents, double from)
      : from_(from), was_in_view_(static_cast<std::size_t>(agents), true),
        open_(static_cast<std::size_t>(agents), -1) {}

  /// Takes the record of one control period (call for every period, in order).
  void observe(const cotrack::sim::StepRecord& r) {
    if (r.time < from_) return;
    for (std::size_t k = 0; k < was_in_view_.size(); ++k) {
      const bool in_view = r.agent[k].in_view;
      if (was_in_view_[k] && !in_view) {
        open_[k] = static_cast<int>(losses_.size());
        losses_.push_back({static_cast<int>(k), r.time, -1});
      }
      if (in_view && open_[k] >= 0) {
        Loss& l = losses_[static_cast<std::size_t>(open_[k])];
        l.regain_s = r.time - l.lost_at;
        open_[k] = -1;
      }
      was_in_view_[k] = in_view;
    }
  }

  /// Every loss so far, in the order they began.
  const std::vector<Loss>& losses() const { return losses_; }
  /// Number of losses, summed over agents.
  int lost_events() const { return static_cast<int>(losses_.size()); }
  /// Losses not regained (so far: still open).
  int never_regained() const {
    return static_cast<int>(std::count_if(losses_.begin(), losses_.end(), [](const Loss& l) { return l.regain_s < 0; }));
  }
  /// Regain times of the regained losses [s].
  std::vector<double> regain_times() const {
    std::vector<double> t;
    for (const Loss& l : losses_)
      if (l.regain_s >= 0) t.push_back(l.regain_s);
    return t;
  }
  /// Longest regain time of a regained loss [s] (0 without one).
  double regain_max_s() const {
    double m = 0;
    for (const Loss& l : losses_) m = std::max(m, l.regain_s);
    return m;
  }

 private:
  double from_;
  std::vector<bool> was_in_view_;
  std::vector<int> open_;  ///< per agent: index of its open loss in losses_, < 0: none
  std::vector<Loss> losses_;
};

}  // namespace cotrack_examples
