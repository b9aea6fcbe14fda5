"""The layout of the fault-recovery task's arrays: the observation, the reward terms and
termination codes, the kernel's config vector and scratch, and the per-aircraft state
(:data:`STATE_ARRAYS`, from which :class:`~fault_aircraft_env.task.FaultTask` allocates its
arrays and the kernel's :data:`~fault_aircraft_env.task_kernels.Batch` takes its fields).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from .dynamics import N_OUT
from .failures import N_FAULT
from .params import N_PACKED
from .turbulence import N_GUST_STATE

OBS_CLIP = 10.0
OBS_LABELS = (
    "h_err",  # (h - h_ref) / 100 m
    "V_err",  # (V - V_ref) / 10 m/s
    "psi_err",  # wrap(psi - psi_ref) / 0.5 rad
    "phi",  # bank / 0.5 rad
    "theta",  # pitch / 0.5 rad
    "alpha",  # / 0.1 rad
    "beta",  # / 0.1 rad
    "p",  # / 0.5 rad/s
    "q",  # / 0.5 rad/s
    "r",  # / 0.5 rad/s
    "h_dot",  # climb rate / 20 m/s
    "altitude",  # (h - 4000 m) / 1000 m
    "airspeed",  # (V - 160 m/s) / 40 m/s
    "int_h_err",  # integral of h_err / altitude_scale_m (the reward scale) dt / 10 s, held in +-OBS_CLIP
    "int_V_err",
    "int_psi_err",
    "pos_dT1",  # effector positions, -1..1 over travel
    "pos_dT2",
    "pos_de",
    "pos_da",
    "pos_dr",
    "pos_ih",
    "fdi_dT1",  # fault-detection signal per effector: 1 once detected
    "fdi_dT2",
    "fdi_de",
    "fdi_da",
    "fdi_dr",
    "fdi_ih",
)
N_OBS = len(OBS_LABELS)
# entries 0 .. O_INT - 1 are (value - OBS_OFFSET) / OBS_SCALE, value in SI units and rad: the one
# definition the kernel's observer and every decoder (baselines.base.decode_batch) use
OBS_SCALE = np.array([100.0, 10.0, 0.5, 0.5, 0.5, 0.1, 0.1, 0.5, 0.5, 0.5, 20.0, 1000.0, 40.0])
OBS_OFFSET = np.array([0.0] * 11 + [4000.0, 160.0])
O_H_ERR, O_V_ERR, O_PSI_ERR, O_PHI, O_THETA, O_ALPHA, O_BETA, O_P, O_Q, O_R, O_HDOT, O_ALT, O_AIRSPEED = range(13)
O_INT = OBS_LABELS.index("int_h_err")  # first of the three error integrals
O_POS = OBS_LABELS.index("pos_dT1")  # first of the six effector positions
O_FDI = OBS_LABELS.index("fdi_dT1")  # first of the six fault-detection flags (exact, never noisy)
assert OBS_SCALE.size == OBS_OFFSET.size == O_INT == OBS_LABELS.index("int_h_err")
INTEGRAL_TIME_S = 10.0
_TMP_GUST = 12 + N_OBS  # kernel scratch: command (6), errors (6), raw observation, gust (3), normals
_TMP_NORMALS = _TMP_GUST + 3
_N_TMP_NORMALS = N_GUST_STATE + O_FDI  # per aircraft and step: the gust filters' noise, then the sensors'
N_TMP = _TMP_NORMALS + _N_TMP_NORMALS

REWARD_TERMS = ("altitude", "airspeed", "heading", "bank", "sideslip", "smoothness", "crash")
TERMINATION_REASONS = (
    "",
    "nonfinite",
    "ground_impact",
    "stall",
    "overspeed",
    "underspeed",
    "load_factor",
    "attitude",
    "altitude_loss",
    "out_of_model",
)
# termination codes: the index of the reason in TERMINATION_REASONS (0: none)
(
    CODE_NONFINITE,
    CODE_GROUND,
    CODE_STALL,
    CODE_OVERSPEED,
    CODE_UNDERSPEED,
    CODE_LOAD_FACTOR,
    CODE_ATTITUDE,
    CODE_ALTITUDE_LOSS,
    CODE_OUT_OF_MODEL,
) = range(1, 10)
_TERMINATION_OBJ = np.array(TERMINATION_REASONS, dtype=object)  # indexed by code: the batch info's reasons

# action half-range about the trim ("trim_offset" mode): throttle ratio, then rad
ACTION_AUTHORITY = np.array([1.0, 1.0, math.radians(25.0), math.radians(25.0), math.radians(30.0), math.radians(9.0)])

# cfg vector layout for the kernel
_C_W = 0  # 6 weights: altitude, airspeed, heading, bank, sideslip, smoothness
_C_S = 6  # 6 scales (SI): m, m/s, rad, rad, rad, action units
_C_PEN = 12
_C_ALTLOSS = 13
_C_ABS = 14
_C_DT = 15
_C_ALPHA_MAX = 16
_C_ALPHA_MIN = 17
_C_VMAX = 18
_C_VMIN = 19
_C_NZMAX = 20
_C_NZMIN = 21
_C_PHIMAX = 22
_C_THMAX = 23
_C_NOISE = 24  # sensor noise std (observation units)
_C_TURB = 25  # 1 with turbulence
_C_WIND = 26  # 3: mean wind, NED
_N_CFG = 29


class StateArray(NamedTuple):
    """One per-aircraft array of the task: ``(n, *shape)`` of ``dtype``, filled with ``fill`` at
    construction. ``kernel``: the compiled step reads or writes it (a field of ``Batch``);
    ``restored``: a failed reset puts it back as it was (``FaultTask.reset_many``)."""

    name: str
    shape: tuple[int, ...]
    dtype: Any
    fill: float
    kernel: bool
    restored: bool
    doc: str


STATE_ARRAYS = (
    StateArray("X", (12,), np.float64, 0.0, True, True, "state"),
    StateArray("ACT", (6,), np.float64, 0.0, True, True, "effector positions"),
    StateArray("JAM", (4,), np.float64, math.nan, True, True, "latched jam positions (NaN until a jam latches)"),
    StateArray("A", (6,), np.float64, 0.0, True, False, "the actions of the step being taken"),
    StateArray("A_TRIM", (6,), np.float64, 0.0, True, True, "the pre-failure trim: the centre of relative actions"),
    StateArray("FAULT", (N_FAULT,), np.float64, 0.0, True, True, "fault table"),
    StateArray("PAR", (N_PACKED,), np.float64, 0.0, True, True, "the aircraft each flies (packed parameters)"),
    StateArray("WIND", (3,), np.float64, 0.0, True, True, "wind, NED"),
    StateArray("T", (), np.float64, 0.0, True, True, "time"),
    StateArray("REF", (3,), np.float64, 0.0, True, True, "references: altitude, airspeed, heading"),
    StateArray("INTEG", (3,), np.float64, 0.0, True, True, "error integrals"),
    StateArray("DETECT", (6,), np.float64, math.inf, True, True, "detection times per effector"),
    StateArray("PREV", (6,), np.float64, 0.0, True, True, "previous actions"),
    StateArray("NOISE", (N_OBS,), np.float64, 0.0, True, True, "sensor noise of this step"),
    StateArray("BIAS", (N_OBS,), np.float64, 0.0, True, True, "sensor bias of the episode"),
    StateArray("KEY", (2,), np.uint64, 0, True, True, "the episode's key of the counter-based generator"),
    StateArray("STEP", (), np.int64, 0, True, True, "decision steps taken in the episode (the generator's counter)"),
    StateArray("GUST", (N_GUST_STATE,), np.float64, 0.0, True, True, "Dryden filter states"),
    StateArray("TURB_LEVEL", (), np.int64, 0, True, True, "the turbulence level flown: a row of the gust parameters"),
    StateArray("Y", (N_OUT,), np.float64, 0.0, True, True, "outputs"),
    StateArray("OBS", (N_OBS,), np.float32, 0.0, True, True, "observations"),
    StateArray("TERMS", (len(REWARD_TERMS),), np.float64, 0.0, True, True, "reward terms"),
    StateArray("R", (), np.float64, 0.0, True, True, "rewards"),
    StateArray("CODE", (), np.int64, 0, True, True, "termination codes (index of TERMINATION_REASONS)"),
    StateArray("ACTIVE", (), np.bool_, 1, True, False, "only these aircraft are stepped"),
    StateArray("DAMAGE_DETECT", (), np.float64, math.inf, False, True, "when the generic damage flag rises"),
    StateArray("recoverable", (), np.bool_, 1, False, True, "whether steady flight exists after the failure"),
    StateArray(
        "trimmable_at_condition", (), np.bool_, 1, False, True, "whether it exists at the pre-failure condition"
    ),
    StateArray("ONSET", (), np.float64, math.inf, False, True, "first failure onset, s"),
)
