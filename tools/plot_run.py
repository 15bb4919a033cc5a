#!/usr/bin/python3
"""Plots of a formation run: the paper's figures for our runs.

  plot_run.py --metrics RUN/metrics.jsonl --out RUN/learning_curve.png
      Learning curve (paper Fig. 2): mean episode reward, final formation error and the fraction
      of episodes with a collision against training episodes.
  plot_run.py --trajectories traj.csv --out-dir DIR [--episode 0] [--controller learned]
      From `formation eval --trajectories`: DIR/trajectories.png (paths with heading arrows,
      Fig. 7), DIR/velocities.png (x and y velocities over time, Figs. 4-6) and
      DIR/formation_error.png (formation error over time).

Uses Debian's python3-matplotlib (run with /usr/bin/python3).
"""
import argparse
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

COLORS = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
          "tab:pink", "tab:gray"]


def read_metrics(path):
    rows = []
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line:
                continue
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                pass  # a torn last line of a killed run
    return [r for r in rows if r.get("interval_episodes", 0) > 0 and r.get("episode_reward") is not None]


def plot_learning_curve(metrics_path, out_path):
    rows = read_metrics(metrics_path)
    if not rows:
        print(f"plot_run.py: {metrics_path}: no interval with finished episodes", file=sys.stderr)
        return 1
    episodes = [r["episodes"] for r in rows]
    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    axes[0].plot(episodes, [r["episode_reward"] for r in rows], color="tab:blue")
    axes[0].set_ylabel("mean episode reward")
    axes[0].set_title("Learning curve (cf. paper Fig. 2)")
    axes[1].plot(episodes, [r["formation_error"] for r in rows], color="tab:orange")
    axes[1].set_yscale("log")
    axes[1].axhline(0.1, color="gray", linestyle="--", linewidth=0.8, label="0.1 m")
    axes[1].set_ylabel("final formation error [m]")
    axes[1].legend(loc="upper right")
    axes[2].plot(episodes, [r["collision_fraction"] for r in rows], color="tab:red")
    axes[2].set_ylabel("episodes with a collision")
    axes[2].set_xlabel("training episodes (all formations)")
    axes[2].set_ylim(bottom=0)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out_path, dpi=120)
    plt.close(fig)
    return 0


def read_trajectories(path, controller, episode):
    steps = {}
    with open(path) as f:
        for row in csv.DictReader(f):
            if controller and row["controller"] != controller:
                continue
            if int(row["episode"]) != episode:
                continue
            steps.setdefault(int(row["robot"]), []).append(
                {k: (float(v) if k not in ("controller",) else v) for k, v in row.items()})
    for rows in steps.values():
        rows.sort(key=lambda r: r["step"])
    return steps


def finite_difference_velocities(rows):
    """(t, vx, vy) of the axle centre between consecutive rows."""
    t = [r["t"] for r in rows[1:]]
    dts = [rows[k]["t"] - rows[k - 1]["t"] for k in range(1, len(rows))]
    vx = [(rows[k]["x"] - rows[k - 1]["x"]) / dts[k - 1] for k in range(1, len(rows))]
    vy = [(rows[k]["y"] - rows[k - 1]["y"]) / dts[k - 1] for k in range(1, len(rows))]
    return t, vx, vy


def draw_paths(robots, out_path, caption):
    """Fig. 7: paths of the hand points (the controlled points) with heading arrows, start and
    desired positions; the thin line is the axle centre. `robots`: {index: rows with t, x, y,
    theta, hand_x, hand_y, desired_x, desired_y}."""
    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    for i, rows in sorted(robots.items()):
        c = COLORS[i % len(COLORS)]
        ax.plot([r["hand_x"] for r in rows], [r["hand_y"] for r in rows], color=c,
                label=f"robot {i + 1}")
        ax.plot([r["x"] for r in rows], [r["y"] for r in rows], color=c, linewidth=0.6,
                alpha=0.5)
        every = max(1, len(rows) // 12)
        for r in rows[::every]:
            ax.arrow(r["hand_x"], r["hand_y"], 0.25 * math.cos(r["theta"]),
                     0.25 * math.sin(r["theta"]), head_width=0.08, head_length=0.08, color=c,
                     alpha=0.8, length_includes_head=True)
        ax.plot(rows[0]["hand_x"], rows[0]["hand_y"], "o", color=c)
        ax.plot(rows[-1]["desired_x"], rows[-1]["desired_y"], "x", color=c, markersize=10)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"Hand-point paths ({caption}); o start, x slot")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(out_path, dpi=120)
    plt.close(fig)


def draw_velocities(series, out_path, caption):
    """Figs. 4-6: x and y velocities of the axle centres over time. `series`: {index: (t, vx,
    vy)}."""
    fig, axes = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for i, (t, vx, vy) in sorted(series.items()):
        c = COLORS[i % len(COLORS)]
        axes[0].plot(t, vx, color=c, label=f"robot {i + 1}")
        axes[1].plot(t, vy, color=c)
    axes[0].set_ylabel("x velocity [m/s]")
    axes[1].set_ylabel("y velocity [m/s]")
    axes[1].set_xlabel("time [s]")
    axes[0].set_title(f"Velocities ({caption}; cf. paper Figs. 4-6)")
    axes[0].legend(loc="upper right", fontsize=8)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out_path, dpi=120)
    plt.close(fig)


def draw_formation_error(robots, out_path, caption):
    """Formation error over time: per robot and the team mean. `robots`: {index: rows with t and
    error}, the same times for every robot."""
    fig, ax = plt.subplots(figsize=(7, 4))
    steps = None
    for i, rows in sorted(robots.items()):
        c = COLORS[i % len(COLORS)]
        ax.plot([r["t"] for r in rows], [r["error"] for r in rows], color=c, alpha=0.6,
                label=f"robot {i + 1}")
        steps = [r["t"] for r in rows]
    mean = [sum(rows[k]["error"] for rows in robots.values()) / len(robots)
            for k in range(len(steps))]
    ax.plot(steps, mean, color="black", linewidth=2, label="mean")
    ax.axhline(0.1, color="gray", linestyle="--", linewidth=0.8)
    ax.set_yscale("log")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("formation error [m]")
    ax.set_title(f"Formation error ({caption})")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out_path, dpi=120)
    plt.close(fig)


def draw_trajectory_figures(robots, velocity_series, out_dir, caption):
    """DIR/trajectories.png, DIR/velocities.png, DIR/formation_error.png."""
    os.makedirs(out_dir, exist_ok=True)
    draw_paths(robots, os.path.join(out_dir, "trajectories.png"), caption)
    draw_velocities(velocity_series, os.path.join(out_dir, "velocities.png"), caption)
    draw_formation_error(robots, os.path.join(out_dir, "formation_error.png"), caption)


def plot_trajectories(path, out_dir, controller, episode):
    robots = read_trajectories(path, controller, episode)
    if not robots:
        print(f"plot_run.py: {path}: no rows for controller '{controller}' episode {episode}",
              file=sys.stderr)
        return 1
    caption = f"{controller or 'all'}, episode {episode}"
    velocities = {i: finite_difference_velocities(rows) for i, rows in robots.items()}
    draw_trajectory_figures(robots, velocities, out_dir, caption)
    return 0


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--metrics", help="metrics.jsonl of a run")
    p.add_argument("--out", help="output PNG of the learning curve")
    p.add_argument("--trajectories", help="CSV of formation eval --trajectories")
    p.add_argument("--out-dir", help="directory for the trajectory figures")
    p.add_argument("--controller", default="", help="controller rows to plot (default: all)")
    p.add_argument("--episode", type=int, default=0)
    a = p.parse_args()
    status = 0
    if a.metrics:
        status |= plot_learning_curve(a.metrics, a.out or os.path.join(os.path.dirname(a.metrics), "learning_curve.png"))
    if a.trajectories:
        status |= plot_trajectories(a.trajectories, a.out_dir or os.path.dirname(a.trajectories) or ".",
                                    a.controller, a.episode)
    if not a.metrics and not a.trajectories:
        p.error("give --metrics and/or --trajectories")
    return status


if __name__ == "__main__":
    sys.exit(main())
