"""The gains of ``pca``, chosen here: ``python scripts/pca_gains.py``.

Flies ``pca`` with each pair of flight-path and bank gains of the grid through total
hydraulic losses (``{"type": "hydraulic_loss"}``) over the hard envelope, in calm air and in
turbulence, and prints survival and mean score per pair; the defaults of
``baselines.pca.PCAPolicy`` are the pair with the best survival, then score.
"""

from __future__ import annotations

import argparse
import itertools
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT)]

from fault_aircraft_env.baselines.pca import PCAPolicy  # noqa: E402
from fault_aircraft_env.baselines.rollout import fly  # noqa: E402
from fault_aircraft_env.env import FaultAircraftEnv  # noqa: E402
from fault_aircraft_env.suites import HARD_SENSORS, HARD_TURBULENCE, _draw_initial, _hard_ranges  # noqa: E402

K_GAMMA = (2.0, 4.0, 8.0)
K_PHI = (0.5, 1.0, 2.0)


def scenarios(n: int, seed: int = 232) -> list[tuple[dict, dict]]:
    """n hydraulic losses at starts drawn over the hard envelope; every other one in turbulence."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        initial = _draw_initial(rng, _hard_ranges())
        env_kwargs = {"episode_s": 90.0, **HARD_SENSORS}
        if i % 2:
            env_kwargs["turbulence"] = HARD_TURBULENCE[int(rng.integers(0, 3))]
        failure = {"type": "hydraulic_loss", "onset_s": float(rng.uniform(5.0, 20.0))}
        out.append(({"failure": failure, "initial": initial}, env_kwargs))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", type=int, default=10)
    args = ap.parse_args(argv)
    cases = scenarios(args.scenarios)
    print("| k_gamma | k_phi | survived | mean score |\n|---|---|---|---|")
    for kg, kp in itertools.product(K_GAMMA, K_PHI):
        scores = []
        for i, (options, env_kwargs) in enumerate(cases):
            env = FaultAircraftEnv(**env_kwargs)
            h = fly(env, PCAPolicy.for_env(env, k_gamma=kg, k_phi=kp), options, seed=1000 + i)
            lost = "termination" in h["info"]
            scores.append(0.0 if lost else 100.0 * h["reward"].sum() / env.config.episode_steps)
        survived = sum(s > 0 for s in scores)
        print(f"| {kg:g} | {kp:g} | {survived} / {len(cases)} | {np.mean(scores):.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
