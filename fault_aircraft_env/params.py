"""Load and validate an aircraft data file into frozen parameters in SI units and radians.

The data file (TOML) holds every number with its unit and source; this module is the
only place where units are converted. It knows nothing about dynamics, envs or policies.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import math
import tomllib
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "N_PACKED",
    "P_CL_LIFT",
    "P_DX_CG",
    "P_DY_CG",
    "P_FIN_LV",
    "P_FIN_ZV",
    "P_IXY",
    "P_IYZ",
    "UNCERTAIN",
    "AircraftParams",
    "ParamIndex",
    "ParamsError",
    "default_params",
    "load_params",
]


class ParamsError(ValueError):
    """An aircraft data file is missing, malformed or non-physical."""


# unit -> factor to SI / radians
_UNITS: dict[str, float] = {
    "-": 1.0,
    "m": 1.0,
    "m^2": 1.0,
    "kg": 1.0,
    "kg m^2": 1.0,
    "N": 1.0,
    "s": 1.0,
    "1/s": 1.0,
    "m/s": 1.0,
    "rad": 1.0,
    "deg": math.pi / 180.0,
    "1/rad": 1.0,
    "1/deg": 180.0 / math.pi,
    "rad/s": 1.0,
    "deg/s": math.pi / 180.0,
}

# Which unit family each key accepts (so "Ixx" in "deg" is rejected).
_ANGLE = ("rad", "deg")
_PER_ANGLE = ("1/rad", "1/deg")
_ANGLE_RATE = ("rad/s", "deg/s")


class ParamIndex(enum.IntEnum):
    """Position of each parameter in the packed float64 vector the compiled kernels read."""

    m = 0
    Ixx = enum.auto()
    Iyy = enum.auto()
    Izz = enum.auto()
    Ixz = enum.auto()
    S = enum.auto()
    b = enum.auto()
    cbar = enum.auto()
    CL0 = enum.auto()
    CLa = enum.auto()
    CDa = enum.auto()
    Cma = enum.auto()
    CLad = enum.auto()
    Cmad = enum.auto()
    CLq = enum.auto()
    Cmq = enum.auto()
    CLde = enum.auto()
    CDde = enum.auto()
    Cmde = enum.auto()
    CLih = enum.auto()
    CDih = enum.auto()
    Cmih = enum.auto()
    CYb = enum.auto()
    Clb = enum.auto()
    Cnb = enum.auto()
    CYp = enum.auto()
    Clp = enum.auto()
    Cnp = enum.auto()
    CYr = enum.auto()
    Clr = enum.auto()
    Cnr = enum.auto()
    CYda = enum.auto()
    Clda = enum.auto()
    Cnda = enum.auto()
    CYdr = enum.auto()
    Cldr = enum.auto()
    Cndr = enum.auto()
    CL1 = enum.auto()
    CD1 = enum.auto()
    K_polar = enum.auto()
    CD0 = enum.auto()
    Cm0 = enum.auto()
    n_engines = enum.auto()
    Tmax_SL = enum.auto()
    xT = enum.auto()
    yT = enum.auto()
    zT = enum.auto()
    iT = enum.auto()
    toe_in = enum.auto()
    C_wm = enum.auto()
    A_inlet = enum.auto()
    dT_min = enum.auto()
    dT_max = enum.auto()
    dT_rate = enum.auto()
    dT_tau = enum.auto()
    de_min = enum.auto()
    de_max = enum.auto()
    da_min = enum.auto()
    da_max = enum.auto()
    dr_min = enum.auto()
    dr_max = enum.auto()
    surface_rate = enum.auto()
    surface_tau = enum.auto()
    ih_min = enum.auto()
    ih_max = enum.auto()
    ih_rate = enum.auto()
    ih_tau = enum.auto()
    alpha_stall = enum.auto()
    alpha_min = enum.auto()
    V_max = enum.auto()
    V_min = enum.auto()
    nz_max = enum.auto()
    nz_min = enum.auto()
    phi_max = enum.auto()
    theta_max = enum.auto()


# derived entries appended to the packed vector: unit thrust direction of engine 1
P_THRUST_EX = len(ParamIndex)
P_THRUST_EY = P_THRUST_EX + 1
P_THRUST_EZ = P_THRUST_EX + 2
# the damaged aircraft's entries (0 for an intact one, never in a data file): the c.g.'s
# offset from the reference point the data are given about (body axes, m), and a rolling
# moment per unit lift coefficient (an asymmetric wing); see dynamics.eom and damage.py
P_DX_CG = P_THRUST_EX + 3
P_DY_CG = P_THRUST_EX + 4
P_CL_LIFT = P_THRUST_EX + 5
# the fin's arm behind and above the c.g. over the span, where a lost fin's shares and mass
# act (damage.fin_shares): geometry, so a perturbed aircraft keeps its nominal arm
P_FIN_LV = P_THRUST_EX + 6
P_FIN_ZV = P_THRUST_EX + 7
# the products of inertia Ixy = int x y dm and Iyz = int y z dm (kg m^2): 0 for a symmetric
# aircraft (optional in a data file), and what a lost wing tip leaves (damage.apply_damage)
P_IXY = P_THRUST_EX + 8
P_IYZ = P_THRUST_EX + 9
N_PACKED = P_THRUST_EX + 10
_DAMAGE_FIELDS = ("dx_cg", "dy_cg", "Cl_lift", "fin_lv_b", "fin_zv_b", "Ixy", "Iyz")
# keys a data file may leave out, with the value they then take: a symmetric aircraft's
_OPTIONAL: dict[str, tuple[str, tuple[str, ...], float]] = {
    "Ixy": ("mass", ("kg m^2",), 0.0),
    "Iyz": ("mass", ("kg m^2",), 0.0),
}

# (section, allowed units) per key; every key is required.
_SCHEMA: dict[str, tuple[str, tuple[str, ...]]] = {
    "m": ("mass", ("kg",)),
    "Ixx": ("mass", ("kg m^2",)),
    "Iyy": ("mass", ("kg m^2",)),
    "Izz": ("mass", ("kg m^2",)),
    "Ixz": ("mass", ("kg m^2",)),
    "S": ("geometry", ("m^2",)),
    "b": ("geometry", ("m",)),
    "cbar": ("geometry", ("m",)),
    **{
        k: ("aero", _PER_ANGLE)
        for k in (
            "CLa CDa Cma CLad Cmad CLq Cmq CLde CDde Cmde CLih CDih Cmih CYb Clb Cnb "
            "CYp Clp Cnp CYr Clr Cnr CYda Clda Cnda CYdr Cldr Cndr"
        ).split()
    },
    **{k: ("aero", ("-",)) for k in ("CL0", "CL1", "CD1", "K_polar", "CD0", "Cm0")},
    "n_engines": ("propulsion", ("-",)),
    "Tmax_SL": ("propulsion", ("N",)),
    "xT": ("propulsion", ("m",)),
    "yT": ("propulsion", ("m",)),
    "zT": ("propulsion", ("m",)),
    "iT": ("propulsion", _ANGLE),
    "toe_in": ("propulsion", _ANGLE),
    "C_wm": ("propulsion", ("-",)),
    "A_inlet": ("propulsion", ("m^2",)),
    "dT_min": ("actuators", ("-",)),
    "dT_max": ("actuators", ("-",)),
    "dT_rate": ("actuators", ("1/s",)),
    "dT_tau": ("actuators", ("s",)),
    **{k: ("actuators", _ANGLE) for k in ("de_min de_max da_min da_max dr_min dr_max ih_min ih_max").split()},
    "surface_rate": ("actuators", _ANGLE_RATE),
    "surface_tau": ("actuators", ("s",)),
    "ih_rate": ("actuators", _ANGLE_RATE),
    "ih_tau": ("actuators", ("s",)),
    "alpha_stall": ("envelope", _ANGLE),
    "alpha_min": ("envelope", _ANGLE),
    "V_max": ("envelope", ("m/s",)),
    "V_min": ("envelope", ("m/s",)),
    "nz_max": ("envelope", ("-",)),
    "nz_min": ("envelope", ("-",)),
    "phi_max": ("envelope", _ANGLE),
    "theta_max": ("envelope", _ANGLE),
}
assert set(_SCHEMA) == {p.name for p in ParamIndex}

_POSITIVE = (
    "m",
    "Ixx",
    "Iyy",
    "Izz",
    "S",
    "b",
    "cbar",
    "Tmax_SL",
    "dT_rate",
    "dT_tau",
    "surface_rate",
    "surface_tau",
    "ih_rate",
    "ih_tau",
    "V_max",
    "V_min",
    "alpha_stall",
    "phi_max",
    "theta_max",
    "nz_max",
)
_NONNEGATIVE = ("K_polar", "CD0", "C_wm", "A_inlet", "yT")
#: what model uncertainty scatters (``AircraftParams.perturbed``): the aerodynamic data (but
#: the reference trim coefficients CL1 and CD1, which the model does not use), mass and inertia
UNCERTAIN: tuple[int, ...] = tuple(
    int(ParamIndex[k])
    for k, (section, _) in _SCHEMA.items()
    if (section == "aero" and k not in ("CL1", "CD1")) or section == "mass"
)


@dataclasses.dataclass(frozen=True)
class AircraftParams:
    """Aircraft parameters in SI units and radians (see the data file for sources).

    Attributes are named as in ``docs/aircraft.md``: mass and inertia (kg, kg m^2),
    geometry (m, m^2), aerodynamic derivatives (1/rad or unitless), propulsion
    (N, m, rad), actuator travel (throttle ratio or rad), rates (1/s or rad/s),
    lags (s) and the flight envelope (rad, m/s, g).
    """

    name: str
    m: float
    Ixx: float
    Iyy: float
    Izz: float
    Ixz: float
    S: float
    b: float
    cbar: float
    CL0: float
    CLa: float
    CDa: float
    Cma: float
    CLad: float
    Cmad: float
    CLq: float
    Cmq: float
    CLde: float
    CDde: float
    Cmde: float
    CLih: float
    CDih: float
    Cmih: float
    CYb: float
    Clb: float
    Cnb: float
    CYp: float
    Clp: float
    Cnp: float
    CYr: float
    Clr: float
    Cnr: float
    CYda: float
    Clda: float
    Cnda: float
    CYdr: float
    Cldr: float
    Cndr: float
    CL1: float
    CD1: float
    K_polar: float
    CD0: float
    Cm0: float
    n_engines: float
    Tmax_SL: float
    xT: float
    yT: float
    zT: float
    iT: float
    toe_in: float
    C_wm: float
    A_inlet: float
    dT_min: float
    dT_max: float
    dT_rate: float
    dT_tau: float
    de_min: float
    de_max: float
    da_min: float
    da_max: float
    dr_min: float
    dr_max: float
    surface_rate: float
    surface_tau: float
    ih_min: float
    ih_max: float
    ih_rate: float
    ih_tau: float
    alpha_stall: float
    alpha_min: float
    V_max: float
    V_min: float
    nz_max: float
    nz_min: float
    phi_max: float
    theta_max: float
    source: str = ""
    dx_cg: float = 0.0
    dy_cg: float = 0.0
    Cl_lift: float = 0.0
    # the fin's arm (P_FIN_LV, P_FIN_ZV); None: from this aircraft's own rudder derivatives, whose
    # side force acts at the fin (lv/b = -Cndr/CYdr, zv/b = Cldr/CYdr). Kept through perturbed()
    # and damage, so that a scattered Cndr/CYdr does not stretch the fin's lever arm
    fin_lv_b: float | None = None
    fin_zv_b: float | None = None
    Ixy: float = 0.0
    Iyz: float = 0.0

    def __post_init__(self) -> None:
        if self.fin_lv_b is None or self.fin_zv_b is None:
            cydr = self.CYdr
            lv, zv = (-self.Cndr / cydr, self.Cldr / cydr) if cydr != 0.0 else (0.0, 0.0)
            object.__setattr__(self, "fin_lv_b", lv if self.fin_lv_b is None else self.fin_lv_b)
            object.__setattr__(self, "fin_zv_b", zv if self.fin_zv_b is None else self.fin_zv_b)

    @functools.cached_property
    def _packed(self) -> np.ndarray:
        values = [getattr(self, p.name) for p in ParamIndex]
        # derived constants the kernels would otherwise recompute every call
        values += [
            math.cos(self.iT) * math.cos(self.toe_in),
            math.cos(self.iT) * math.sin(self.toe_in),
            -math.sin(self.iT),
        ]
        values += [getattr(self, k) for k in _DAMAGE_FIELDS]
        arr = np.array(values, dtype=np.float64)
        arr.setflags(write=False)
        return arr

    def packed(self) -> np.ndarray:
        """The parameters as a read-only float64 vector indexed by :class:`ParamIndex`
        (then the derived entries ``P_THRUST_E*`` and the damage entries ``P_DX_CG``,
        ``P_DY_CG``, ``P_CL_LIFT``), of length ``N_PACKED``."""
        return self._packed

    @classmethod
    def from_packed(cls, vec: np.ndarray, name: str, source: str = "") -> AircraftParams:
        """Validated parameters from a packed vector (a damaged or perturbed aircraft that
        the kernels made); the inverse of :meth:`packed`."""
        vec = np.asarray(vec, dtype=np.float64)
        if vec.shape != (N_PACKED,):
            raise ParamsError(f"a packed parameter vector has shape ({N_PACKED},), got {vec.shape}")
        values = {p.name: float(vec[p]) for p in ParamIndex}
        values |= {k: float(vec[P_DX_CG + i]) for i, k in enumerate(_DAMAGE_FIELDS)}
        new = cls(name=name, source=source, **values)
        _validate(new)
        return new

    def __getstate__(self) -> dict:
        # rebuilt on demand: an unpickled copy would be writeable, and the compiled
        # kernels specialise (and round) differently for writeable and read-only arrays
        return {k: v for k, v in self.__dict__.items() if k != "_packed"}

    @property
    def control_min(self) -> np.ndarray:
        """Lower travel limits, channel order (dT1, dT2, de, da, dr, ih); ratio or rad."""
        return np.array([self.dT_min, self.dT_min, self.de_min, self.da_min, self.dr_min, self.ih_min])

    @property
    def control_max(self) -> np.ndarray:
        """Upper travel limits, channel order (dT1, dT2, de, da, dr, ih); ratio or rad."""
        return np.array([self.dT_max, self.dT_max, self.de_max, self.da_max, self.dr_max, self.ih_max])

    def perturbed(self, scatter: float, rng: np.random.Generator) -> AircraftParams:
        """This aircraft with relative scatter on what a model gets wrong: every aerodynamic
        coefficient and derivative (``UNCERTAIN``), the mass and the inertia, each multiplied
        by 1 + scatter z, z standard normal clipped to +-2 (so no sign flips for scatter <=
        0.3). Draws ``len(UNCERTAIN)`` normals from ``rng``, in ``UNCERTAIN``'s order."""
        z = np.clip(rng.standard_normal(len(UNCERTAIN)), -2.0, 2.0)
        vec = self.packed().copy()
        vec[list(UNCERTAIN)] *= 1.0 + scatter * z
        return AircraftParams.from_packed(vec, f"{self.name} (perturbed)", self.source)

    def replace(self, **changes: Any) -> AircraftParams:
        """A validated copy with some fields changed (SI units, radians)."""
        new = dataclasses.replace(self, **changes)
        _validate(new)
        return new


def _validate(p: AircraftParams) -> None:
    for key in _POSITIVE:
        v = getattr(p, key)
        if not v > 0:
            raise ParamsError(f"{key} = {v!r} must be positive")
    for key in _NONNEGATIVE:
        v = getattr(p, key)
        if not v >= 0:
            raise ParamsError(f"{key} = {v!r} must be non-negative")
    inertia = np.array([[p.Ixx, -p.Ixy, -p.Ixz], [-p.Ixy, p.Iyy, -p.Iyz], [-p.Ixz, -p.Iyz, p.Izz]])
    if not np.all(np.isfinite(inertia)) or np.min(np.linalg.eigvalsh(inertia)) <= 0:
        tensor = (p.Ixx, p.Iyy, p.Izz, p.Ixz, p.Ixy, p.Iyz)
        raise ParamsError(f"inertia (Ixx, Iyy, Izz, Ixz, Ixy, Iyz) = {tensor} is not positive definite")
    if p.n_engines != 2:
        raise ParamsError(f"n_engines = {p.n_engines!r}: only twin-engine aircraft are modelled (allowed: 2)")
    for ch in ("dT", "de", "da", "dr", "ih"):
        lo, hi = getattr(p, f"{ch}_min"), getattr(p, f"{ch}_max")
        if not lo < hi:
            raise ParamsError(f"{ch}_min = {lo!r} must be below {ch}_max = {hi!r}")
    if not (0.0 <= p.dT_min and p.dT_max <= 1.0):
        raise ParamsError(f"throttle limits [{p.dT_min}, {p.dT_max}] must lie within [0, 1]")
    if not p.V_min < p.V_max:
        raise ParamsError(f"V_min = {p.V_min!r} must be below V_max = {p.V_max!r}")
    if not p.nz_min < p.nz_max:
        raise ParamsError(f"nz_min = {p.nz_min!r} must be below nz_max = {p.nz_max!r} (load factor limits, g)")
    if not p.alpha_min < p.alpha_stall:
        raise ParamsError(f"alpha_min = {p.alpha_min!r} must be below alpha_stall = {p.alpha_stall!r}")


def _parse(doc: dict, source: str) -> AircraftParams:
    meta = doc.get("meta", {})
    if not isinstance(meta, dict):
        raise ParamsError(f"{source}: [meta] must be a table (name, description, ...), got {meta!r}")
    values: dict[str, float] = {}
    schema = {k: v[:2] for k, v in _OPTIONAL.items()} | _SCHEMA
    for key, (section, allowed) in schema.items():
        sec = doc.get(section)
        if not isinstance(sec, dict):
            raise ParamsError(f"{source}: missing section [{section}] (needed for key {key!r})")
        entry = sec.get(key)
        if entry is None and key in _OPTIONAL:
            values[key] = _OPTIONAL[key][2]
            continue
        if entry is None:
            raise ParamsError(f"{source}: missing key {key!r} in section [{section}]")
        if not isinstance(entry, dict) or "value" not in entry or "unit" not in entry:
            raise ParamsError(f"{source}: key {key!r} must be a table {{value = ..., unit = ...}}, got {entry!r}")
        value, unit = entry["value"], entry["unit"]
        if not isinstance(unit, str):
            raise ParamsError(f"{source}: key {key!r} has unit {unit!r}; a unit is a string, one of {list(allowed)}")
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParamsError(f"{source}: key {key!r} has non-numeric value {value!r}")
        if not math.isfinite(value):
            raise ParamsError(f"{source}: key {key!r} has non-finite value {value!r}")
        if unit not in _UNITS:
            raise ParamsError(f"{source}: key {key!r} has unknown unit {unit!r}; known units: {sorted(_UNITS)}")
        if unit not in allowed:
            raise ParamsError(f"{source}: key {key!r} has unit {unit!r}; allowed for this key: {list(allowed)}")
        values[key] = float(value) * _UNITS[unit]
    for section, sec in doc.items():
        if section == "meta" or not isinstance(sec, dict):
            continue
        for key in sec:
            if key not in _SCHEMA and key not in _OPTIONAL:
                raise ParamsError(f"{source}: unknown key {key!r} in section [{section}]")
    name = str(meta.get("name", Path(source).stem))
    params = AircraftParams(name=name, source=source, **values)
    _validate(params)
    return params


def load_params(path: str | Path) -> AircraftParams:
    """Load an aircraft data file (TOML, the schema of ``data/thesis_transport.toml``).

    Raises
    ------
    ParamsError
        If the file is missing or unreadable, a section or key is missing, a unit is
        unknown or not allowed for its key, or a value is non-physical (negative mass,
        inertia not positive definite, inverted limits, ...). The message names the key.
    """
    path = Path(path)
    if path.is_dir():
        raise ParamsError(f"aircraft file {str(path)!r} is a folder; allowed is a TOML aircraft data file")
    if not path.is_file():
        raise ParamsError(f"aircraft file {str(path)!r} does not exist")
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ParamsError(f"aircraft file {str(path)!r} is not valid TOML: {exc}") from exc
    return _parse(doc, str(path))


@cache
def default_params() -> AircraftParams:
    """The thesis transport (``data/thesis_transport.toml``), loaded once."""
    ref = resources.files("fault_aircraft_env") / "data" / "thesis_transport.toml"
    doc = tomllib.loads(ref.read_text(encoding="utf-8"))
    return _parse(doc, "thesis_transport.toml")
