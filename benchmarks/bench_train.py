"""Training throughput, SB3 (torch) against SBX (JAX): ``python benchmarks/bench_train.py``.

Builds each algorithm with the hyperparameters of ``agents/hyperparams/ALGO.yml``, as
``train.py`` does, and times ``learn`` for ``--steps`` env steps after a warm-up (the replay
buffer filled past ``learning_starts`` and the first gradient steps taken, or one PPO
rollout and update; JAX's compilation falls in the warm-up). Every measurement runs in a
fresh process with its thread counts set before torch, numba or XLA start, and the
libraries alternate, so that both see the same machine in the same run. Prints env-steps/s
and gradient steps/s per library, algorithm and thread count, with the SBX / SB3 ratio of
each repeat's pair.

Both libraries are timed without CAPS and critic warm-up (``caps=null``; ``agents/actor.py``,
for SBX's SAC and TQC ``agents/actor_sbx.py``): the like-for-like cost of the algorithm itself.
``--lib sb3,sb3-caps`` times what CAPS costs instead: SB3 without it against SB3 with the
YAML's (``python benchmarks/bench_train.py --algo ppo --lib sb3,sb3-caps``), ``--lib
sbx,sbx-caps`` the same for SBX's SAC or TQC, ``--lib sb3-caps,sbx-caps`` the two libraries on SAC's
defaults as train.py runs them, and ``--lib
sb3-adam,sb3`` what the fused Adam, which train.py gives SB3 models, gains over SB3's own
(``agents/training.py::with_fused_adam``).
``--hyperparams`` goes on top, as in train.py.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ON_POLICY = ("ppo", "a2c")
WITH_CAPS = {"sb3-caps": "sb3", "sbx-caps": "sbx"}  # a library with the YAML's CAPS: variants to time
SB3_ADAM = "sb3-adam"  # SB3 with its own per-tensor Adam, not train.py's fused one
VARIANTS = {**WITH_CAPS, SB3_ADAM: "sb3"}  # variant: the library it times


def measure(
    lib: str, algo: str, threads: int, steps: int, residual: str | None, overrides: dict, warm_steps: int = 2000
) -> dict:
    """One measurement, in this process: call it in a fresh one (see ``--one``). The warm-up
    takes ``warm_steps`` env steps, gradient steps from half of them on (off-policy)."""
    from fault_aircraft_env.agents.archive import schedule
    from fault_aircraft_env.agents.options import ResidualSpec
    from fault_aircraft_env.agents.training import (
        _PROJECT_KEYS,
        _make_env,
        algo_class,
        load_hyperparams,
        pinned_threads,
        with_fused_adam,
    )

    with pinned_threads(threads):
        hp = load_hyperparams(algo, overrides)
        caps = hp.get("caps") if lib in WITH_CAPS else None
        model_lib = VARIANTS.get(lib, lib)
        n_envs = int(hp.pop("n_envs", 1))
        env_kwargs = dict(hp.pop("env_kwargs", None) or {})
        # rl-zoo's run keys and this project's own options (agents/training.py reads them), not the algorithm's
        for key in ("n_timesteps", "normalize", "policy", *_PROJECT_KEYS):
            hp.pop(key, None)
        noise_type, noise_std = hp.pop("noise_type", None), float(hp.pop("noise_std", 0.1))
        if noise_type == "normal":  # as train.py builds it
            import numpy as np
            from stable_baselines3.common.noise import NormalActionNoise

            hp["action_noise"] = NormalActionNoise(np.zeros(6), np.full(6, noise_std))
        warm = warm_steps
        if algo in ON_POLICY:
            warm = n_envs * int(hp.get("n_steps", 2048))  # one rollout and its update
            steps = max(steps, warm)  # whole rollouts only
        else:
            hp["learning_starts"] = warm_steps // 2
        hp = {k: schedule(v) for k, v in hp.items()}  # rl-zoo's lin_X, as train.py reads it
        if lib != SB3_ADAM:
            hp = with_fused_adam(algo, model_lib, hp)  # SB3's optimizer as train.py builds it
        venv = _make_env(n_envs, env_kwargs, 0, ResidualSpec.of(residual, None))
        if caps:
            from fault_aircraft_env.agents.actor import actor_options_class

            model = actor_options_class(algo_class(algo, model_lib))("MlpPolicy", venv, seed=0, device="cpu", **hp)
            model.caps = caps
        else:
            model = algo_class(algo, model_lib)("MlpPolicy", venv, seed=0, device="cpu", **hp)
        model.learn(warm)
        t0, g0 = time.perf_counter(), model._n_updates
        model.learn(steps, reset_num_timesteps=False)
        dt = time.perf_counter() - t0
        venv.close()
    # what was timed: PPO's optimizer is its policy's, the off-policy ones' its actor's (SBX's optax has none)
    opt = getattr(model.policy, "optimizer", None) or getattr(getattr(model, "actor", None), "optimizer", None)
    fused = bool(getattr(opt, "defaults", {}).get("fused"))
    caps = bool(getattr(model, "caps", None))
    return {"env_sps": steps / dt, "grad_sps": (model._n_updates - g0) / dt, "fused_adam": fused, "caps": caps}


def _one(lib: str, algo: str, threads: int, args) -> dict:
    cmd = [sys.executable, __file__, "--one", lib, algo, str(threads), "--steps", str(args.steps)]
    if args.residual:
        cmd += ["--residual", args.residual]
    if args.hyperparams:
        cmd += ["--hyperparams", *args.hyperparams]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    if out.returncode:
        raise SystemExit(f"bench_train.py: {lib} {algo} failed:\n{out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _span(xs: list[float]) -> str:
    return f"{min(xs):.0f}-{max(xs):.0f}" if len(xs) > 1 else f"{xs[0]:.0f}"


def main(argv: list[str] | None = None) -> None:
    from fault_aircraft_env.agents.loading import LIBS, SBX_ALGOS, SBX_CAPS_ALGOS
    from fault_aircraft_env.agents.training import TrainError, load_hyperparams, parse_overrides
    from fault_aircraft_env.baselines import RESIDUAL_BASES

    ap = argparse.ArgumentParser(prog="bench_train.py", description=__doc__.splitlines()[0])
    ap.add_argument(
        "--algo", default=",".join(SBX_ALGOS), help=f"comma-separated algorithms (default: {','.join(SBX_ALGOS)})"
    )
    ap.add_argument(
        "--lib",
        default=",".join(LIBS),
        help=f"comma-separated libraries, {' or '.join(WITH_CAPS)} for one with the YAML's CAPS (SBX: SAC "
        f"only), or {SB3_ADAM} for SB3 with its own Adam, not the fused one (default: sb3,sbx)",
    )
    ap.add_argument("--threads", default="1", help="thread counts to compare, e.g. 1,2 (default: 1)")
    ap.add_argument("--steps", type=int, default=6000, help="timed env steps per measurement (default: 6000)")
    ap.add_argument("--repeats", type=int, default=3, help="measurements per library and algorithm (default: 3)")
    ap.add_argument("--residual", choices=RESIDUAL_BASES, help="time the residual agent on this base (SB3 only)")
    ap.add_argument(
        "--hyperparams", nargs="*", action="extend", metavar="KEY=VALUE", help="override the YAML, as train.py does"
    )
    ap.add_argument("--one", nargs=3, metavar=("LIB", "ALGO", "THREADS"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    try:
        overrides = parse_overrides(args.hyperparams)
        if args.one:
            lib, algo, threads = args.one
            print(json.dumps(measure(lib, algo, int(threads), args.steps, args.residual, overrides)))
            return
        algos, libs = args.algo.split(","), args.lib.split(",")
        threads = [int(t) for t in args.threads.split(",")]
        for lib in libs:
            if lib not in (*LIBS, *VARIANTS):
                raise TrainError(f"--lib {lib!r}: allowed {', '.join((*LIBS, *VARIANTS))}")
        sbx_libs = [lib for lib in libs if VARIANTS.get(lib, lib) == "sbx"]
        for algo in algos:
            hp = load_hyperparams(algo, overrides)  # every key taken by every algorithm, checked before timing
            for lib in WITH_CAPS.keys() & set(libs):
                if lib == "sbx-caps" and algo not in SBX_CAPS_ALGOS:
                    having = " and ".join(a.upper() for a in SBX_CAPS_ALGOS)
                    raise TrainError(f"--lib sbx-caps --algo {algo}: CAPS exists for SBX's {having} only")
                if not hp.get("caps"):
                    raise TrainError(f"--lib {lib}: {algo}.yml (with --hyperparams) sets no caps to time")
            if sbx_libs and algo not in SBX_ALGOS:
                raise TrainError(f"--algo {algo!r}: SBX has no {algo.upper()}; choose from {', '.join(SBX_ALGOS)}")
        if args.residual and sbx_libs:
            raise TrainError("--residual: residual agents exist for SB3 only; pass --lib sb3")
        if min(threads) < 1 or args.steps < 1 or args.repeats < 1:
            raise TrainError("--threads, --steps and --repeats must be positive integers")
    except (TrainError, ValueError) as exc:
        ap.error(str(exc))
    import platform

    print(f"bench_train.py: {platform.machine()}, {platform.python_version()}, {args.repeats} repeats")
    for algo in algos:
        for n in threads:
            runs: dict[str, list[dict]] = {lib: [] for lib in libs}
            for _ in range(args.repeats):
                for lib in libs:  # alternating, so that both see the same load
                    runs[lib].append(_one(lib, algo, n, args))
            for lib in libs:
                env = [r["env_sps"] for r in runs[lib]]
                grad = [r["grad_sps"] for r in runs[lib]]
                g = f", {_span(grad)} gradient steps/s" if algo not in ON_POLICY else ""
                print(f"{algo:4s} {lib} threads {n}: {_span(env)} env-steps/s{g}")
            if len(libs) == 2:
                key = "env_sps"
                ratios = [b[key] / a[key] for a, b in zip(runs[libs[0]], runs[libs[1]], strict=True)]
                print(
                    f"{algo:4s} {libs[1]}/{libs[0]} threads {n}: {min(ratios):.2f}-{max(ratios):.2f}x "
                    f"(median {statistics.median(ratios):.2f}x)"
                )


if __name__ == "__main__":
    main()
