#!/usr/bin/env python3
"""Drives formation.FormationEnv with the analytic baseline (consensus + proportional hand-point
control, envs/analytic_controller.h) for one episode and prints the final formation error.

    PYTHONPATH=build/release/python python3 python/examples/python_env.py [--formations B]
"""

import argparse

import numpy as np

import formation


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--formations", type=int, default=64)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--gain", type=float, default=2.0)
    args = parser.parse_args()

    env = formation.FormationEnv(num_formations=args.formations, seed=args.seed,
                                 threads=args.threads)
    obs = env.reset()
    horizon = int(env.params["horizon"])
    total_reward = np.zeros(env.num_formations)
    # The last step of an episode resets the formations; stop one before it to read the final
    # state (env.next_observations() would also show it after the reset).
    for _ in range(horizon - 1):
        obs, rewards, _ = env.step(env.analytic_actions(gain=args.gain))
        total_reward += rewards.mean(axis=1)
    # Observation features 0, 1 of robot i: p_i^d - h_i, its hand point's error.
    error = np.linalg.norm(obs[:, :, 0:2], axis=2).mean(axis=1)
    print(f"{env.num_formations} formations of {env.num_robots} robots, {horizon - 1} steps: "
          f"final error mean {error.mean():.4f} m, max {error.max():.4f} m; "
          f"mean return {total_reward.mean():.2f}")


if __name__ == "__main__":
    main()
