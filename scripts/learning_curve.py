"""Learning curve of a training run: ``python scripts/learning_curve.py RUN_DIR [RUN_DIR ...] --out FILE``.

Plots the validation-suite score (or, with ``--metric survival``, the survival rate)
against environment steps from each run's ``eval.csv``, with the LQR and SDRE figures on
the same validation scenarios as horizontal lines (computed here, with the evaluator,
under the settings all the runs validated with). The runs must share a validation suite,
the one of their task (``validation`` or ``validation_hard``). Runs validated on different
numbers of its scenarios get one pair of lines per number, each labelled with it.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from fault_aircraft_env.agents.policies import policy_for_spec
from fault_aircraft_env.agents.run_config import RunConfig
from fault_aircraft_env.agents.tasks import validation_setup
from fault_aircraft_env.atomic import atomic_save
from fault_aircraft_env.evaluation import run_suite, score_policy
from fault_aircraft_env.suites import load_suite

# --metric: the eval.csv column, the summary key of the baselines' lines, the scale, the axis label
METRICS = {
    "score": ("score", 1.0, "validation score (0-100, crashes 0)"),
    "survival": ("survival_rate", 100.0, "validation survival (%)"),
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--out", type=Path, default=Path("results/learning_curve.png"))
    ap.add_argument("--scenarios", type=int, default=None, help="validation scenarios (default: as the runs used)")
    ap.add_argument("--metric", choices=tuple(METRICS), default="score", help="what to plot (default: score)")
    args = ap.parse_args(argv)
    summary_key, scale, ylabel = METRICS[args.metric]
    name_folders = len({run.parent.name for run in args.runs}) > 1  # runs of several folders: say which
    fig, ax = plt.subplots(figsize=(8, 4.5))
    counts: list[int] = []  # validation scenarios of each run (or --scenarios for all)
    configs = []
    folders: dict[str, int] = {}  # several folders: one colour per folder, a line style per run in it
    for i, run in enumerate(args.runs):
        rows = list(csv.DictReader((run / "eval.csv").open()))
        cfg = RunConfig.read(run)
        if cfg is None:
            print(
                f"learning_curve.py: {run}: no config.json (a run folder made by train.py is expected)", file=sys.stderr
            )
            return 2
        configs.append(cfg)
        label = cfg.algo.upper() + (f" residual on {cfg.residual}" if cfg.residual else "")
        if cfg.task and cfg.task != "default":  # runs that differ by their task alone read apart
            label += f", {cfg.task} task"
        hp = cfg.hyperparams
        if cfg.resumed_from:  # its exploration is the resumed model's, not a setting of this leg
            label += ", resumed"
        elif cfg.residual:
            label += f", exploration log-std {hp.get('residual_log_std', -3.0)}"
        for key in ("trim_offset_penalty",):  # the training cost the curves differ by
            if hp.get(key):
                label += f", {key} {hp[key]}"
        label += f" (seed {cfg.seed})"
        if name_folders:
            label += f", {run.parent.name}"
        ys = [scale * float(r[args.metric]) for r in rows]
        style: dict[str, str] = {"color": _FOLDER_COLOURS[i % len(_FOLDER_COLOURS)]}  # one folder: a colour per run
        if name_folders:
            k = folders.setdefault(run.parent.name, len(folders))
            j = sum(r.parent.name == run.parent.name for r in args.runs[:i])  # earlier runs of its folder
            style = {"color": _FOLDER_COLOURS[k % len(_FOLDER_COLOURS)], "ls": _STYLES[j % len(_STYLES)]}
        ax.plot([int(r["timesteps"]) for r in rows], ys, marker="o", ms=3, label=label, **style)
        counts.append(args.scenarios or cfg.eval_scenarios)
    setups = [validation_setup(c.task, c.env_kwargs, c.env_overrides) for c in configs]
    if len({name for name, _ in setups}) > 1:
        print("learning_curve.py: the runs were validated on different suites (tasks)", file=sys.stderr)
        return 2
    suite_name = setups[0][0]
    # the settings every run validated with (a crash penalty, which no score depends on, may differ)
    env_kwargs = {k: v for k, v in setups[0][1].items() if all(k in e and e[k] == v for _, e in setups)}
    full = load_suite(suite_name)
    several = len(set(counts)) > 1
    for n_sc in sorted(set(counts)):
        suite = dict(full, scenarios=full["scenarios"][:n_sc])
        for name, style in _reference_lines(configs):
            res = run_suite([name], suite, policy_for_spec, env_overrides=env_kwargs)
            value = scale * score_policy(res[name])["summary"][summary_key]
            label = f"{name.upper()} ({value:.1f}" + (f", {n_sc} scenarios)" if several else ")")
            ax.axhline(value, ls=style[1:], color=style[0], alpha=1.0 if n_sc == max(counts) else 0.5, label=label)
            print(f"{name}: {args.metric} {value:.2f} on {n_sc} validation scenarios")
    ax.set_xlabel("environment steps")
    ax.set_ylabel(ylabel)
    ax.set_ylim(0, 100)
    ax.grid(True, alpha=0.3)
    if len(args.runs) > 4:  # a long legend would hide the curves: it goes under the axes
        fig.set_size_inches(8, 4.5 + 0.2 * (len(args.runs) + 2))
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.15), fontsize="small", ncol=1, frameon=False)
    else:
        ax.legend(loc="lower right", fontsize="small", framealpha=0.9)
    fig.tight_layout()
    # tight: a long label under the axes is kept whole, not cut at the figure's edge
    atomic_save(args.out, lambda fh: fig.savefig(fh, format="png", dpi=110, bbox_inches="tight"))
    print(f"wrote {args.out}")
    return 0


def _reference_lines(configs: list[RunConfig]) -> list[tuple[str, str]]:
    """(policy, matplotlib colour + line style) of the horizontal lines: LQR and SDRE, and the
    base of any residual run that is neither (``lqr_soft_stab``), so that a residual agent's
    curve can be read against the controller it corrects."""
    bases = sorted({c.residual for c in configs if c.residual} - {"lqr", "sdre"})
    return [("lqr", "k--"), ("sdre", "r:")] + [(b, f"{'gmc'[i % 3]}-.") for i, b in enumerate(bases)]


# line styles of the runs of one folder (five seeds each get their own)
_STYLES = ("-", "--", ":", "-.", (0, (5, 1, 1, 1, 1, 1)))
# run colours (one per folder when the runs come from several), none of them the reference
# lines' (black, red, green, magenta, cyan)
_FOLDER_COLOURS = ("C0", "C1", "C4", "C5", "C7", "C8")


if __name__ == "__main__":
    raise SystemExit(main())
