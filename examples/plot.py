#!/usr/bin/python3
"""Turns the example programs' CSV files into PNG figures like the thesis's.

Usage: /usr/bin/python3 examples/plot.py [DIR]   (default: out/)

Needs matplotlib and numpy (Debian: python3-matplotlib). Every CSV the
examples write that is present in DIR becomes one or more PNGs next to it:

  optimal_config_single.csv -> optimal_config_single.png   (thesis figure 6.5)
  optimal_config_dual.csv   -> optimal_config_dual.png      (6.7), _attitude.png (6.8), _top.png (6.6)
  one_vs_two.csv            -> one_vs_two.png               (6.9)
  static_setups.csv         -> static_setups.png            (table 6.2, static tests)
  track_moving_N.csv        -> track_moving_N.png (6.11/6.13), _measurements.png (6.14), _inputs.png (6.12)
  track_random_N.csv (+ _losses.csv) -> track_random.png   (regain times and visible fractions, N = 1, 2)
  timing_histogram.csv      -> timing_histogram.png         (6.15)
  heterogeneous.csv         -> heterogeneous.png
  campaign.csv (+ campaign_losses.csv) -> campaign.png     (tools/campaign: tr P, regain and step time histograms)
"""

import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402

AXES = ("x", "y", "z")


def load(path):
    return np.genfromtxt(path, delimiter=",", names=True)


def trace_norm(values):
    v = values[np.isfinite(values) & (values > 0)]
    if v.size == 0:
        return LogNorm(1e-6, 1e-3)
    return LogNorm(v.min(), max(v.max(), v.min() * 1.01))


def coloured(ax, t, y, c, norm, size=4):
    """A line drawn as points whose colour is the covariance trace."""
    return ax.scatter(t, y, c=c, s=size, cmap="jet", norm=norm, linewidths=0)


def colourbar(fig, sc, axes, label="tr P [m²]"):
    fig.colorbar(sc, ax=axes, label=label, shrink=0.9)


def save(fig, path, written):
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)


def euler(qw, qx, qy, qz):
    roll = np.arctan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
    pitch = np.arcsin(np.clip(2 * (qw * qy - qz * qx), -1, 1))
    yaw = np.arctan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    return np.degrees(roll), np.degrees(pitch), np.degrees(yaw)


def plot_single(d, out, written):
    norm = trace_norm(d["trP"])
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True, constrained_layout=True)
    runs = np.unique(d["run"])
    for run in runs:
        r = d[d["run"] == run]
        for ax, a in zip(axes[:3], AXES):
            sc = coloured(ax, r["t"], r[a], r["trP"], norm)
            ax.annotate(f"{int(run)}", (r["t"][0], r[a][0]), fontsize=8)
    for ax, a in zip(axes[:3], AXES):
        ax.set_ylabel(f"{a} [m]")
        ax.grid(alpha=0.3)
    last = d[(d["run"] == runs[-1]) & (d["perception_on"] > 0)]
    coloured(axes[3], last["t"], last["cost_total"], last["trP"], norm)
    axes[3].set_yscale("log")
    axes[3].set_ylabel(f"NMPC cost (run {int(runs[-1])})")
    axes[3].set_xlabel("t [s]")
    axes[3].grid(alpha=0.3)
    axes[0].set_title("One quadrotor, static target at the origin: 4 starts (thesis fig. 6.5)")
    colourbar(fig, sc, axes)
    save(fig, os.path.join(out, "optimal_config_single.png"), written)


def disturbance_lines(axes, d):
    for t in d["t"][d["disturbance"] > 0]:
        for ax in axes:
            ax.axvline(t, color="k", lw=0.6, ls="--", alpha=0.6)


def plot_dual(d, out, written):
    norm = trace_norm(d["trP"])
    fig, axes = plt.subplots(5, 1, figsize=(9, 11), sharex=True, constrained_layout=True)
    for i, marker in ((0, "quad 0"), (1, "quad 1")):
        for ax, a in zip(axes[:3], AXES):
            sc = coloured(ax, d["t"], d[f"a{i}_{a}"], d["trP"], norm)
            ax.annotate(marker, (d["t"][-1], d[f"a{i}_{a}"][-1]), fontsize=8)
    for ax, a in zip(axes[:3], AXES):
        ax.set_ylabel(f"{a} [m]")
        ax.grid(alpha=0.3)
    axes[3].plot(d["t"], d["ray_dot"], "k", lw=1)
    axes[3].axhline(0, color="grey", lw=0.5)
    axes[3].set_ylabel("normalised ray dot")
    axes[3].grid(alpha=0.3)
    on = d["cost_perception"] > 0
    coloured(axes[4], d["t"][on], d["cost_total"][on], d["trP"][on], norm)
    axes[4].set_yscale("log")
    axes[4].set_ylabel("NMPC cost")
    axes[4].set_xlabel("t [s]")
    axes[4].grid(alpha=0.3)
    disturbance_lines(axes, d)
    axes[0].set_title("Two quadrotors under step disturbances (dashed) (thesis fig. 6.7)")
    colourbar(fig, sc, axes)
    save(fig, os.path.join(out, "optimal_config_dual.png"), written)

    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True, constrained_layout=True)
    for i in (0, 1):
        angles = euler(d[f"a{i}_qw"], d[f"a{i}_qx"], d[f"a{i}_qy"], d[f"a{i}_qz"])
        for ax, name, ang in zip(axes, ("roll", "pitch", "yaw"), angles):
            ax.plot(d["t"], ang, lw=1, label=f"quad {i}")
            ax.set_ylabel(f"{name} [deg]")
            ax.grid(alpha=0.3)
    axes[0].legend()
    axes[2].set_xlabel("t [s]")
    disturbance_lines(axes, d)
    axes[0].set_title("Attitude of both quadrotors (thesis fig. 6.8)")
    save(fig, os.path.join(out, "optimal_config_dual_attitude.png"), written)

    fig, ax = plt.subplots(figsize=(6, 6), constrained_layout=True)
    for i in (0, 1):
        ax.plot(d[f"a{i}_x"], d[f"a{i}_y"], lw=1, label=f"quad {i}")
        ax.plot(d[f"a{i}_x"][-1], d[f"a{i}_y"][-1], "o")
    ax.plot(0, 0, "k*", ms=12, label="target")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title("Top view; dots: final configuration (thesis fig. 6.6)")
    save(fig, os.path.join(out, "optimal_config_dual_top.png"), written)


def plot_one_vs_two(d, out, written):
    fig, ax = plt.subplots(figsize=(9, 4.5), constrained_layout=True)
    ax.semilogy(d["t"], d["trP_1"], "C0", lw=1.2, label="IKF, 1 quadrotor")
    ax.semilogy(d["t"], d["nmpc_trP_1"], "C0--", lw=1, label="NMPC embedded (1 interval ahead), 1 quadrotor")
    ax.semilogy(d["t"], d["trP_2"], "C3", lw=1.2, label="IKF, 2 quadrotors")
    ax.semilogy(d["t"], d["nmpc_trP_2"], "C3--", lw=1, label="NMPC embedded, 2 quadrotors")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("tr P [m²]")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    ax.set_title("Target covariance with one and with two quadrotors (thesis fig. 6.9)")
    save(fig, os.path.join(out, "one_vs_two.png"), written)


def plot_static(d, out, written):
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    labels = ["a: 1 centred", "b: 1 shifted", "c: 2 level", "d: 2 tilted"]
    ax.bar(labels, d["mean_trP"], color=["C0", "C1", "C2", "C3"])
    ax.set_yscale("log")
    ax.set_ylabel("mean tr P [m²]")
    for i, v in enumerate(d["mean_trP"]):
        ax.annotate(f"{v:.2e}", (i, v), ha="center", va="bottom", fontsize=8)
    ax.set_title("Static set-ups at 1 m (thesis fig. 6.10, table 6.2)")
    save(fig, os.path.join(out, "static_setups.png"), written)


def agents_in(d):
    n = 0
    while f"a{n}_x" in d.dtype.names:
        n += 1
    return n


def plot_track(d, name, out, written):
    n = agents_in(d)
    norm = trace_norm(d["trP"])
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True, constrained_layout=True)
    for ax, a in zip(axes[:3], AXES):
        ax.plot(d["t"], d[f"target_{a}"], "k", lw=1.5, label="target")
        for i in range(n):
            sc = coloured(ax, d["t"], d[f"a{i}_{a}"], d["trP"], norm)
        ax.set_ylabel(f"{a} [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left")
    on = d["cost_perception"] > 0
    coloured(axes[3], d["t"][on], d["cost_total"][on], d["trP"][on], norm)
    axes[3].set_yscale("log")
    axes[3].set_ylabel("NMPC cost")
    axes[3].set_xlabel("t [s]")
    axes[3].grid(alpha=0.3)
    axes[0].set_title(f"Tracking with {n} quadrotor(s) (thesis fig. {'6.11' if n == 1 else '6.13'})")
    colourbar(fig, sc, axes)
    save(fig, os.path.join(out, f"{name}.png"), written)

    rows = n + 4
    fig, axes = plt.subplots(rows, 1, figsize=(9, 2.1 * rows), sharex=True, constrained_layout=True)
    for a, c in zip(AXES, ("C0", "C1", "C2")):
        axes[0].plot(d["t"], d[f"target_{a}"], c, lw=1, label=a)
    axes[0].set_ylabel("truth [m]")
    axes[0].legend(ncol=3, loc="upper left")
    for i in range(n):
        for a, c in zip(AXES, ("C0", "C1", "C2")):
            axes[1 + i].plot(d["t"], d[f"a{i}_meas_{a}"], c + ".", ms=2)
        axes[1 + i].set_ylabel(f"quad {i} meas. [m]")
    for a, c in zip(AXES, ("C0", "C1", "C2")):
        axes[n + 1].plot(d["t"], d[f"est_{a}"], c, lw=1)
    axes[n + 1].set_ylabel("IKF estimate [m]")
    for a, c in zip(AXES, ("C0", "C1", "C2")):
        axes[n + 2].plot(d["t"], d[f"est_{a}"] - d[f"target_{a}"], c, lw=1)
    axes[n + 2].set_ylabel("estimate - truth [m]")
    for i in range(n):
        axes[n + 3].semilogy(d["t"], d[f"a{i}_trR"], ".", ms=2, label=f"tr R quad {i}")
    axes[n + 3].semilogy(d["t"], d["trP"], "k", lw=1, label="tr P (IKF)")
    axes[n + 3].set_ylabel("[m²]")
    axes[n + 3].legend(loc="upper left", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title("Measurements, estimate and truth (thesis fig. 6.14)")
    save(fig, os.path.join(out, f"{name}_measurements.png"), written)

    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True, constrained_layout=True)
    for r in range(4):
        axes[0].plot(d["t"], d[f"a0_gamma_{r}"], lw=0.8, label=f"rotor {r}")
        axes[1].plot(d["t"], d[f"a0_rate_{r}"], lw=0.8)
    for ax, lo, hi in ((axes[0], "a0_gamma_min", "a0_gamma_max"), (axes[1], "a0_rate_min", "a0_rate_max")):
        ax.plot(d["t"], d[lo], "k--", lw=1)
        ax.plot(d["t"], d[hi], "k--", lw=1)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("rotor force γ [N]")
    axes[1].set_ylabel("input u = dγ/dt [N/s]")
    axes[1].set_xlabel("t [s]")
    axes[0].legend(ncol=4, fontsize=8)
    axes[0].set_title("Quadrotor 0: inputs and their bounds (dashed) (thesis fig. 6.12)")
    save(fig, os.path.join(out, f"{name}_inputs.png"), written)


def plot_track_random(teams, out, written):
    """teams: {agents: (missions, losses)} of track_random."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), constrained_layout=True)
    top = max([3.5] + [float(np.max(l["regain_s"])) for _, l in teams.values() if l.size])
    bins = np.linspace(0, top * 1.02, 40)
    for n, (missions, losses) in sorted(teams.items()):
        regained = losses["regain_s"][losses["regained"] == 1] if losses.size else np.array([])
        never = int(np.sum((losses["regained"] == 0) & (losses["censored"] == 0))) if losses.size else 0
        label = f"{n} quadrotor(s): {regained.size} regained, {never} never"
        axes[0].hist(regained, bins=bins, alpha=0.6, label=label)
        fell = missions["min_agent_height_m"] < 0
        line = axes[1].plot(missions["seed"][~fell], missions["visible_fraction"][~fell], "o", ms=4,
                            label=f"{n} quadrotor(s)")[0]
        axes[1].plot(missions["seed"][fell], missions["visible_fraction"][fell], "x", ms=5, color=line.get_color(),
                     label=f"{n} quadrotor(s), an agent fell below z = 0 ({int(np.sum(fell))})")
    axes[0].axvline(3.0, color="k", ls="--", lw=1, label="3 s")
    axes[0].set_yscale("log")
    axes[0].set_xlabel("time to regain the target after a loss [s]")
    axes[0].set_ylabel("losses")
    axes[0].legend(fontsize=8)
    axes[1].set_xlabel("mission seed")
    axes[1].set_ylabel("visible fraction (any agent)")
    axes[1].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    count = len(next(iter(teams.values()))[0])
    fig.suptitle(f"Random target walks: {count} missions per team size")
    save(fig, os.path.join(out, "track_random.png"), written)


def plot_timing(d, out, written):
    fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
    width = d["bin_hi_us"][0] - d["bin_lo_us"][0]
    centres = 0.5 * (d["bin_lo_us"] + d["bin_hi_us"]) / 1000
    ax.bar(centres - width / 4000, d["percent_1"], width=width / 2000, label="1 quadrotor")
    ax.bar(centres + width / 4000, d["percent_2"], width=width / 2000, label="2 quadrotors")
    ax.set_xlabel("computation time per control step [ms]")
    ax.set_ylabel("share of steps [%]")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(f"NMPC step time, {width:.0f} µs bins (thesis fig. 6.15: 0.5 ms bins)")
    save(fig, os.path.join(out, "timing_histogram.png"), written)


def plot_heterogeneous(d, out, written):
    names = {0: "team (quad + hex)", 1: "quadrotor alone", 2: "hexarotor alone"}
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True, constrained_layout=True)
    for c, label in names.items():
        r = d[d["case"] == c]
        axes[0].semilogy(r["t"], r["trP"], lw=1.2, label=label)
    axes[0].set_ylabel("tr P [m²]")
    axes[0].legend()
    team = d[d["case"] == 0]
    axes[1].plot(team["t"], team["hex_tilt_deg"], "C3", lw=1.2, label="hexarotor tilt (team)")
    hex_alone = d[d["case"] == 2]
    axes[1].plot(hex_alone["t"], hex_alone["hex_tilt_deg"], "C3--", lw=1, label="hexarotor tilt (alone)")
    axes[1].set_ylabel("tilt [deg]")
    axes[1].legend()
    for a, c in zip(AXES, ("C0", "C1", "C2")):
        axes[2].plot(team["t"], team[f"hex_{a}"] - team[f"hex_{a}"][0], c, lw=1, label=f"hex {a}")
        axes[2].plot(team["t"], team[f"quad_{a}"], c + ":", lw=1, label=f"quad {a}")
    axes[2].set_ylabel("hex displacement / quad position [m]")
    axes[2].set_xlabel("t [s]")
    axes[2].legend(ncol=3, fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title("Heterogeneous team: precise narrow quadrotor camera, noisy wide hexarotor camera")
    save(fig, os.path.join(out, "heterogeneous.png"), written)


def plot_campaign(d, losses, out, written):
    fig, axes = plt.subplots(1, 3, figsize=(14, 4), constrained_layout=True)
    ok = d[d["steps"] > 0]
    for col, label in (("trP_p50", "median"), ("trP_p90", "90th percentile")):
        v = ok[col][np.isfinite(ok[col]) & (ok[col] > 0)]
        if v.size:
            axes[0].hist(v, bins=np.logspace(np.log10(v.min()), np.log10(v.max() * 1.01), 40), alpha=0.6, label=label)
    axes[0].set_xscale("log")
    axes[0].set_xlabel("tr P per mission [m²]")
    axes[0].set_ylabel("missions")
    axes[0].legend()
    if losses is not None and losses.size:
        regained = np.atleast_1d(losses["regain_s"])[np.atleast_1d(losses["regained"]) == 1]
        axes[1].hist(regained, bins=40, color="C2")
        axes[1].axvline(3.0, color="k", ls="--", lw=1, label="3 s")
        axes[1].legend()
        axes[1].set_title(f"{regained.size} regained, {np.sum(np.atleast_1d(losses['regained']) == 0)} not")
    axes[1].set_xlabel("time to regain the target after a loss [s]")
    axes[1].set_ylabel("losses")
    for col, label in (("step_us_p50", "median"), ("step_us_p99", "99th percentile")):
        axes[2].hist(ok[col] / 1000, bins=40, alpha=0.6, label=label)
    axes[2].set_xlabel("NMPC step time per mission [ms]")
    axes[2].set_ylabel("missions")
    axes[2].legend()
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(f"Mission campaign: {len(d)} missions")
    save(fig, os.path.join(out, "campaign.png"), written)


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "out"
    written = []
    path = lambda name: os.path.join(out, name)  # noqa: E731
    if os.path.exists(path("optimal_config_single.csv")):
        plot_single(load(path("optimal_config_single.csv")), out, written)
    if os.path.exists(path("optimal_config_dual.csv")):
        plot_dual(load(path("optimal_config_dual.csv")), out, written)
    if os.path.exists(path("one_vs_two.csv")):
        plot_one_vs_two(load(path("one_vs_two.csv")), out, written)
    if os.path.exists(path("static_setups.csv")):
        plot_static(load(path("static_setups.csv")), out, written)
    for n in (1, 2):
        name = f"track_moving_{n}"
        if os.path.exists(path(name + ".csv")):
            plot_track(load(path(name + ".csv")), name, out, written)
    teams = {}
    for n in (1, 2):
        name = f"track_random_{n}"
        if os.path.exists(path(name + ".csv")) and os.path.exists(path(name + "_losses.csv")):
            teams[n] = (np.atleast_1d(load(path(name + ".csv"))), np.atleast_1d(load(path(name + "_losses.csv"))))
    if teams:
        plot_track_random(teams, out, written)
    if os.path.exists(path("timing_histogram.csv")):
        plot_timing(load(path("timing_histogram.csv")), out, written)
    if os.path.exists(path("heterogeneous.csv")):
        plot_heterogeneous(load(path("heterogeneous.csv")), out, written)
    if os.path.exists(path("campaign.csv")):
        losses = load(path("campaign_losses.csv")) if os.path.exists(path("campaign_losses.csv")) else None
        plot_campaign(np.atleast_1d(load(path("campaign.csv"))), losses, out, written)
    if not written:
        print(f"plot.py: no example CSV files in {out}/")
        return 1
    for w in written:
        print(f"wrote {w}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
