"""Score policies on a seeded benchmark suite: ``python evaluate.py --policy lqr``.

Defaults: the ``default`` suite with the four classical baselines (none, trim, lqr,
sdre); prints one table row per policy and failure type. See ``--help``.
"""

from __future__ import annotations

import sys

from fault_aircraft_env.agents.evaluate_cli import main

if __name__ == "__main__":
    sys.exit(main())
