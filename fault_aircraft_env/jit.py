"""How the per-step kernels are compiled.

:data:`njit_noalloc` is ``numba.njit(cache=True)`` without numba's reference counting
(its internal ``_nrt=False`` option, numba 0.68). It is for functions that allocate
nothing and only read and write arrays their caller owns: the equations of motion, the
RK4 step, the actuators and one aircraft's task step. With reference counting every
array view such a function makes (``work[0]``, ``b.X[i]``) costs an atomic increment and
decrement of its parent's count, and in the threaded kernel both threads' atomics hit the
same counters: under ``perf`` those were the hottest instructions of the kernel.
Without them one aircraft's step ran 1.56x as fast and the 1024-aircraft kernel 1.1-1.16x
(``benchmarks/bench_core.py`` at the commits before and after). Such a function cannot allocate
(numba refuses to compile an allocation without the runtime), so the rule enforces
itself. The arithmetic is unchanged, so results are the same bit for bit.
"""

from __future__ import annotations

import functools

from numba import njit

__all__ = ["njit_noalloc"]

njit_noalloc = functools.partial(njit, cache=True, _nrt=False)
