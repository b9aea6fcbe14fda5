"""Training callbacks: score the agent on the validation suite beside LQR, keep the best."""

from __future__ import annotations

import math
import shutil
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback

from fault_aircraft_env.atomic import atomic_write_csv
from fault_aircraft_env.evaluation import run_suite, score_policy
from fault_aircraft_env.report import survival_text
from fault_aircraft_env.suites import load_suite

__all__ = ["ValidationCallback"]


class ValidationCallback(BaseCallback):
    """Every ``eval_freq`` env steps, fly the current (deterministic) agent through the
    first ``n_scenarios`` of a validation suite (``suite``: ``validation``, or
    ``validation_hard`` for the hard task; seeds disjoint from every evaluation suite),
    with ``env_kwargs`` over each scenario's own settings, and log ``eval/score`` and
    ``eval/survival`` with ``eval/lqr_score`` beside them, so the learning curve shows where
    the agent stands against the classical reference. The best model is saved with ``save_best(folder)``;
    ``eval.csv`` holds the curve, with the wall time since training started (``wall_s``,
    validation included) so that a time-to-agent can be read off it, and ``columns()``'s
    figures beside each row when given. With ``keep_last`` each scored model is also saved
    as ``candidates/step_N/``, the latest ``keep_last`` of them kept, for the final selection
    (:mod:`agents.selection`)."""

    def __init__(
        self,
        run_dir: Path,
        eval_freq: int,
        n_scenarios: int,
        make_agent,
        save_best,
        env_kwargs: dict[str, Any],
        reference: str = "lqr",
        verbose: int = 0,
        suite: str = "validation",
        columns: Callable[[], dict[str, Any]] | None = None,
        keep_last: int = 0,
    ):
        super().__init__(verbose)
        self.run_dir = Path(run_dir)
        self.eval_freq = int(eval_freq)
        self.suite = load_suite(suite)
        self.suite["scenarios"] = self.suite["scenarios"][:n_scenarios]
        self.make_agent = make_agent
        self.save_best = save_best
        self.env_kwargs = dict(env_kwargs)
        self.reference = reference
        self.columns = columns
        self.keep_last = int(keep_last)
        self.rows: list[dict[str, Any]] = []
        self.best = -math.inf
        self._next = self.eval_freq
        self.reference_score: float | None = None
        self._t0 = time.monotonic()

    def _score(self, spec: str, factory) -> tuple[float, float]:
        res = run_suite([spec], self.suite, factory, env_overrides=self.env_kwargs)
        s = score_policy(res[spec])["summary"]
        return float(s["score"]), float(s["survival_rate"])

    def _on_training_start(self) -> None:
        from .policies import policy_for_spec

        # a resumed run starts at its model's step count: the next score is due at the next
        # multiple of eval_freq, not at every step until the count from zero catches up (a
        # resumed 8M-step PPO run scored the same model eight times over its first 8 steps)
        self._next = (self.num_timesteps // self.eval_freq + 1) * self.eval_freq
        self._t0 = time.monotonic()
        self.reference_score, self.reference_survival = self._score(self.reference, policy_for_spec)
        self.evaluate()

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next += self.eval_freq
            self.evaluate()
        return True

    def finish(self) -> None:
        """Score the final model unless the last score was of it: ``eval.csv`` always ends at
        the end of training (a short run would otherwise hold only the untrained row)."""
        if not self.rows or self.rows[-1]["timesteps"] != self.num_timesteps:
            self.evaluate()

    def _keep_candidate(self) -> None:
        from .selection import CANDIDATES

        folder = self.run_dir / CANDIDATES
        self.save_best(folder / f"step_{self.num_timesteps}")
        kept = sorted(folder.glob("step_*"), key=lambda p: int(p.name.removeprefix("step_")))
        for old in kept[: -self.keep_last]:
            shutil.rmtree(old)

    def evaluate(self) -> None:
        agent = self.make_agent()
        score, survival = self._score("agent", lambda _spec, env: agent.for_env(env))
        self.logger.record("eval/score", score)
        self.logger.record("eval/survival", survival)
        self.logger.record(f"eval/{self.reference}_score", self.reference_score)
        self.rows.append(
            {
                "timesteps": self.num_timesteps,
                "score": score,
                "survival": survival,
                f"{self.reference}_score": self.reference_score,
                f"{self.reference}_survival": self.reference_survival,
                "wall_s": round(time.monotonic() - self._t0, 1),
            }
            | (self.columns() if self.columns is not None else {})
        )
        if score > self.best:
            self.best = score
            self.save_best(self.run_dir / "best")
        if self.keep_last:
            self._keep_candidate()
        atomic_write_csv(self.run_dir / "eval.csv", self.rows)
        if self.verbose:
            print(
                f"[eval] {self.num_timesteps} steps: score {score:.1f} (survival {survival_text(survival)}), "
                f"{self.reference} {self.reference_score:.1f}",
                flush=True,
            )
