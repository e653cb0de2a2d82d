#!/usr/bin/env python3
"""What a campaign's failing missions have in common (docs/campaign.md).

Usage: python3 tools/campaign/failures.py [DIR]   (default: out/campaign)

Reads DIR/campaign.csv (tools/campaign) and prints, with the standard library
only:
- per team: missions, tracking success (every resolved loss regained within
  3 s, as the campaign's summary counts it), missions with a loss never
  regained, with a failed or capped step, and the median of the missions'
  median tr P;
- per team and drawn quantity (target speed, wind, latency, dropout, ...):
  tracking success in each third of its range, so that a quantity the
  failures share shows as a success rate that falls from one third to the next.
"""

import csv
import statistics
import sys
from pathlib import Path

# Drawn quantities recorded per mission, with their units.
DRAWN = [
    ("max_target_speed", "m/s"),
    ("wind_force", "N"),
    ("latency_max", "s"),
    ("dropout_max", ""),
    ("outlier_probability", ""),
    ("position_noise", "m"),
    ("mass_scale_min", ""),
    ("rotor_time_constant_max", "s"),
    ("obstacles", ""),
]


def tracked(m):
    """Whether every resolved loss of the mission was regained within 3 s."""
    return int(m["regained_within_3s"]) == int(m["lost_events"]) - int(m["censored_losses"])


def percent(part, whole):
    return 100.0 * part / whole if whole else float("nan")


def by_team(missions):
    print(f"{'team':10} {'missions':>8} {'tracked %':>9} {'never regained':>14} {'failed step':>11} "
          f"{'capped step':>11} {'median trP':>10}")
    teams = sorted({m["team"] for m in missions})
    for team in teams + ["all"]:
        ms = [m for m in missions if team in ("all", m["team"])]
        never = sum(1 for m in ms if int(m["regained_within_3s"]) + int(m["censored_losses"]) < int(m["lost_events"]))
        failed = sum(1 for m in ms if int(m["status_qp_failed"]) + int(m["status_numerical_failure"]) > 0)
        capped = sum(1 for m in ms if int(m["status_qp_iteration_limit"]) > 0)
        trp = statistics.median(float(m["trP_p50"]) for m in ms)
        print(f"{team:10} {len(ms):8d} {percent(sum(map(tracked, ms)), len(ms)):9.1f} {never:14d} {failed:11d} "
              f"{capped:11d} {trp:10.3g}")


def by_quantity(missions, team):
    """Per team: the per-agent extremes (latency_max, mass_scale_min, ...) are
    taken over the team's agents, so across teams they mostly sort by size."""
    print(f"\n{team}: tracking success by third of each drawn quantity (moving targets only):")
    missions = [m for m in missions if m["team"] == team]
    moving = [m for m in missions if m["static_target"] == "0"]
    for name, unit in DRAWN:
        ms = sorted(moving, key=lambda m: float(m[name]))
        thirds = [ms[i * len(ms) // 3:(i + 1) * len(ms) // 3] for i in range(3)]
        cells = []
        for t in thirds:
            if not t:
                continue
            lo, hi = float(t[0][name]), float(t[-1][name])
            cells.append(f"{lo:.3g}-{hi:.3g}{unit}: {percent(sum(map(tracked, t)), len(t)):5.1f} %")
        print(f"  {name:24} " + "   ".join(cells))
    static = [m for m in missions if m["static_target"] != "0"]
    print(f"  static target: {percent(sum(map(tracked, static)), len(static)):.1f} % of {len(static)}, "
          f"moving: {percent(sum(map(tracked, moving)), len(moving)):.1f} % of {len(moving)}")


def main():
    folder = Path(sys.argv[1] if len(sys.argv) > 1 else "out/campaign")
    with open(folder / "campaign.csv", newline="") as f:
        missions = [m for m in csv.DictReader(f) if m["crash"] == "none"]
    if not missions:
        sys.exit(f"{folder / 'campaign.csv'}: no completed mission")
    by_team(missions)
    for team in sorted({m["team"] for m in missions}):
        by_quantity(missions, team)


if __name__ == "__main__":
    main()
