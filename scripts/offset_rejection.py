"""How much of a correction added to its commands a controller lets through:
``python scripts/offset_rejection.py``.

A residual agent's correction reaches the aircraft as an offset on the base controller's
commands. This flies each classical base through a suite (by default the first 40 scenarios
of ``validation_damage``, the damage task's validation seeds) with a constant ``--offset``
added to one command channel at a time, and prints the mean score and survival against the
base alone. A base whose figures do not move rejects such a correction as an input
disturbance: INDI, whose increments cancel any moment it measures but did not ask for, is
the case in point (docs/learned_agents.md).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fault_aircraft_env.baselines import RESIDUAL_BASES, make_policy
from fault_aircraft_env.evaluation import run_suite
from fault_aircraft_env.report import survival_text
from fault_aircraft_env.state import CONTROL_LABELS as CHANNELS
from fault_aircraft_env.suites import load_suite


class Offset:
    """``base``'s commands plus a constant offset on one channel, clipped to the action box."""

    def __init__(self, base, channel: int, offset: float):
        self.base = base
        self.shift = np.zeros(6)
        self.shift[channel] = offset

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        action, state = self.base.predict(observation, state, episode_start, deterministic)
        return np.clip(action + self.shift, -1.0, 1.0), state


def offset_policy(spec: str, env):
    """The policy for ``spec`` = ``BASE`` or ``BASE+CHANNEL@OFFSET`` (module level, so worker
    processes can build it)."""
    name, _, shift = spec.partition("+")
    base = make_policy(name, env)
    if not shift:
        return base
    channel, offset = shift.split("@")
    return Offset(base, CHANNELS.index(channel), float(offset))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", default="validation_damage", help="a shipped suite or JSON (default validation_damage)")
    ap.add_argument("--episodes", type=int, default=40, help="the suite's first N scenarios (default 40)")
    ap.add_argument("--bases", default="indi,lqr_soft_stab", help=f"comma-separated, of {', '.join(RESIDUAL_BASES)}")
    ap.add_argument("--channels", default="dT1,de,da,dr", help=f"comma-separated, of {', '.join(CHANNELS)}")
    ap.add_argument("--offset", type=float, default=0.4, help="added to the command, -1..1 units (default 0.4)")
    ap.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    args = ap.parse_args(argv)
    bases, channels = args.bases.split(","), args.channels.split(",")
    for given, allowed, what in ((bases, RESIDUAL_BASES, "base"), (channels, CHANNELS, "channel")):
        bad = [b for b in given if b not in allowed]
        if bad:
            ap.error(f"{what} {bad[0]!r}: allowed {', '.join(allowed)}")
    if not (np.isfinite(args.offset) and 0 < abs(args.offset) <= 2):
        ap.error(f"--offset {args.offset!r}: allowed a number in [-2, 0) or (0, 2]")
    for flag, value in (("--episodes", args.episodes), ("--workers", args.workers)):
        if value < 1:
            ap.error(f"{flag} {value}: allowed 1 or more")
    try:
        suite = load_suite(args.suite)
    except (ValueError, OSError) as exc:
        ap.error(f"{exc}")
    specs = {(b, c): b if c == "-" else f"{b}+{c}@{args.offset:g}" for b in bases for c in ("-", *channels)}
    rows = run_suite(list(specs.values()), suite, offset_policy, workers=args.workers, episodes=args.episodes)
    print(f"{args.suite}, first {args.episodes} scenarios, offset {args.offset:g} on one channel")
    print(f"{'base':<14} {'channel':>9} {'survival':>9} {'score':>7} {'change':>7}")
    for (b, c), spec in specs.items():
        score = float(np.mean([r["score"] for r in rows[spec]]))
        alone = float(np.mean([r["score"] for r in rows[b]]))
        survival = survival_text(float(np.mean([r["survived"] for r in rows[spec]])))
        print(f"{b:<14} {c:>9} {survival:>9} {score:7.2f} {score - alone:+7.2f}")


if __name__ == "__main__":
    try:
        main()
    except KeyboardInterrupt:  # it writes nothing but its table: nothing is left half-done
        print("offset_rejection.py: interrupted", file=sys.stderr)
        raise SystemExit(130) from None
