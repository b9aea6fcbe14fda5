"""The algorithms train.py and the loaders know, and the library each trains with: a leaf
module, which the run's settings, the loaders and the training all read."""

from __future__ import annotations

from fault_aircraft_env.baselines import PolicyError

__all__ = ["ALGOS", "DEFAULT_LIBS", "LIBS", "SBX_ALGOS", "SBX_CAPS_ALGOS", "SBX_ONLY", "algo_class", "default_lib"]

ALGOS = ("sac", "ppo", "td3", "tqc", "a2c", "ddpg", "crossq")
# the learning libraries: Stable-Baselines3 (torch; sb3-contrib for TQC), the project's stack, and
# SBX (JAX; in the ``rl`` extra), the same authors' faster implementation of the same API
LIBS = ("sb3", "sbx")
SBX_ALGOS = ("sac", "ppo", "td3", "tqc", "ddpg", "crossq")  # the algorithms SBX has
SBX_ONLY = ("crossq",)  # CrossQ (Bhatt et al., ICLR 2024): no SB3 twin
SBX_CAPS_ALGOS = ("sac", "tqc")  # those whose SBX update takes CAPS (agents/actor_sbx.py)
# the library an algorithm trains with unless --lib says otherwise: SBX for the two whose
# agents it trains as SB3 does in a fraction of the wall time (docs/learned_agents.md, "A
# faster learner"), SB3 for the others; what SBX lacks asks for --lib sb3 (critic warm-up), or
# takes SB3 by itself (residual agents: agents/training.py)
DEFAULT_LIBS = {"sac": "sbx", "tqc": "sbx", "crossq": "sbx"}
_SBX_NAMES = {"crossq": "CrossQ"}  # SBX's class names that are not the name in capitals


def default_lib(algo: str) -> str:
    """The library ``algo`` trains with when none is asked for (``DEFAULT_LIBS``, else SB3)."""
    return DEFAULT_LIBS.get(algo, "sb3")


def algo_class(name: str, lib: str = "sb3"):
    """The class of an algorithm name: SB3's (or sb3-contrib's), or SBX's with ``lib="sbx"``."""
    name = name.lower()
    if name not in ALGOS:
        raise PolicyError(f"unknown algorithm {name!r}; choose from {', '.join(ALGOS)}")
    if lib not in LIBS:
        raise PolicyError(f"unknown library {lib!r}; choose from {', '.join(LIBS)}")
    if lib == "sbx":
        if name not in SBX_ALGOS:
            raise PolicyError(f"SBX has no {name.upper()}; with --lib sbx choose from {', '.join(SBX_ALGOS)}")
        try:
            import sbx
        except ImportError as exc:
            raise PolicyError(f"SBX models need SBX: pip install -c constraints.txt -e '.[rl]' ({exc})") from exc
        return getattr(sbx, _SBX_NAMES.get(name, name.upper()))
    if name in SBX_ONLY:
        raise PolicyError(f"{name} exists in SBX only: use --lib sbx (its default)")
    try:
        if name == "tqc":
            from sb3_contrib import TQC

            return TQC
        import stable_baselines3 as sb3
    except ImportError as exc:
        raise PolicyError(
            f"{name.upper()} models need the rl extra: pip install -c constraints.txt -e '.[rl]' "
            f"(or pip install 'fault-aircraft-env[rl]'; {exc})"
        ) from None
    return getattr(sb3, name.upper())
