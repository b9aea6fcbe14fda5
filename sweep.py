"""Train algorithms x seeds on Ray: ``python sweep.py --algo sac,tqc,ppo --seeds 0-4``. See ``--help``."""

from __future__ import annotations

import sys

from fault_aircraft_env.agents.sweep_cli import main

if __name__ == "__main__":
    sys.exit(main())
