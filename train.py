"""Train an SB3 agent on FaultAircraft-v0: ``python train.py --algo sac``. See ``--help``."""

from __future__ import annotations

import sys

from fault_aircraft_env.agents.train_cli import main

if __name__ == "__main__":
    sys.exit(main())
