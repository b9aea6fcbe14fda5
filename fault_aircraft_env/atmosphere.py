"""International Standard Atmosphere (ISO 2533 / ICAO), 0-32 km geopotential altitude.

Layers: troposphere (lapse -6.5 K/km to 11 km), tropopause (isothermal to 20 km) and
the lower stratosphere (+1 K/km to 32 km). Altitudes are geopotential, as in the
thesis and the ICAO tables. The compiled kernel extrapolates the outer layers beyond
the range (the env terminates long before that matters); :func:`isa` rejects them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["G0", "GAMMA_AIR", "H_MAX", "RHO_SL", "R_AIR", "isa", "isa_kernel"]

G0 = 9.80665  # m/s^2
R_AIR = 287.05287  # J/(kg K)
GAMMA_AIR = 1.4
T_SL = 288.15  # K
P_SL = 101325.0  # Pa
RHO_SL = P_SL / (R_AIR * T_SL)  # 1.225 kg/m^3
H_MAX = 32000.0  # m

_L0 = -0.0065
_H1 = 11000.0
_T1 = T_SL + _L0 * _H1  # 216.65 K
_P1 = P_SL * (_T1 / T_SL) ** (-G0 / (_L0 * R_AIR))
_H2 = 20000.0
_P2 = _P1 * math.exp(-G0 * (_H2 - _H1) / (R_AIR * _T1))
_L2 = 0.001


@njit(cache=True, inline="always")
def isa_kernel(h: float) -> tuple[float, float, float, float]:
    """(T [K], p [Pa], rho [kg/m^3], a [m/s]) at geopotential altitude h [m]."""
    if h < _H1:
        T = T_SL + _L0 * h
        p = P_SL * (T / T_SL) ** (-G0 / (_L0 * R_AIR))
    elif h < _H2:
        T = _T1
        p = _P1 * math.exp(-G0 * (h - _H1) / (R_AIR * _T1))
    else:
        T = _T1 + _L2 * (h - _H2)
        p = _P2 * (T / _T1) ** (-G0 / (_L2 * R_AIR))
    rho = p / (R_AIR * T)
    a = math.sqrt(GAMMA_AIR * R_AIR * T)
    return T, p, rho, a


def isa(h_m: float | np.ndarray) -> dict[str, np.ndarray]:
    """ISA temperature, pressure, density and speed of sound at altitude ``h_m``.

    Parameters
    ----------
    h_m : float or array
        Geopotential altitude in metres, within [-1000, 32000].

    Returns
    -------
    dict with ``T`` (K), ``p`` (Pa), ``rho`` (kg/m^3), ``a`` (m/s), ``sigma`` (rho/rho_SL).
    """
    h = np.asarray(h_m, dtype=float)
    if not np.all(np.isfinite(h)) or np.any(h < -1000.0) or np.any(h > H_MAX):
        raise ValueError(f"altitude {h_m!r} m is outside the modelled atmosphere [-1000, {H_MAX:.0f}] m")
    out = np.array([isa_kernel(float(hh)) for hh in h.ravel()]).reshape(*h.shape, 4)
    T, p, rho, a = np.moveaxis(out, -1, 0)
    return {"T": T, "p": p, "rho": rho, "a": a, "sigma": rho / RHO_SL}
