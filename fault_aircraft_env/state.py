"""State and control order, axes and units, defined once.

Body axes: x forward, y right, z down. Earth axes: north, east, down internally;
altitude is reported positive up. Everything in SI units and radians.
"""

from __future__ import annotations

import enum

__all__ = ["CONTROL_LABELS", "CONTROL_UNITS", "OUTPUT_LABELS", "STATE_LABELS", "STATE_UNITS", "Ctrl", "X", "Y"]


class X(enum.IntEnum):
    """Index of each entry of the 12-element state vector."""

    u = 0  # body x velocity, m/s
    v = 1  # body y velocity, m/s
    w = 2  # body z velocity, m/s
    p = 3  # roll rate, rad/s
    q = 4  # pitch rate, rad/s
    r = 5  # yaw rate, rad/s
    phi = 6  # bank, rad
    theta = 7  # pitch, rad
    psi = 8  # heading, rad
    x_N = 9  # north position, m
    y_E = 10  # east position, m
    h = 11  # altitude, m, positive up


STATE_LABELS = ("u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "x_N", "y_E", "h")
STATE_UNITS = ("m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s", "rad", "rad", "rad", "m", "m", "m")


class Ctrl(enum.IntEnum):
    """Index of each effector channel.

    Signs (Roskam / AAA): ``de > 0`` trailing edge down (nose down), ``ih > 0`` nose down,
    ``da > 0`` right wing down, ``dr > 0`` trailing edge left (nose left).
    Engine 1 is the LEFT engine (y = -yT), engine 2 the RIGHT.
    """

    dT1 = 0  # throttle ratio of engine 1 (left), 0..1
    dT2 = 1  # throttle ratio of engine 2 (right), 0..1
    de = 2  # elevator, rad
    da = 3  # aileron, rad
    dr = 4  # rudder, rad
    ih = 5  # stabilizer incidence, rad


CONTROL_LABELS = ("dT1", "dT2", "de", "da", "dr", "ih")
CONTROL_UNITS = ("-", "-", "rad", "rad", "rad", "rad")


class Y(enum.IntEnum):
    """Index of each output of :func:`fault_aircraft_env.dynamics.derivatives` with outputs."""

    alpha = 0  # angle of attack, rad
    beta = 1  # sideslip, rad
    V = 2  # true airspeed, m/s
    qbar = 3  # dynamic pressure, Pa
    mach = 4  # Mach number
    nx = 5  # load factor along body x (aero + thrust force / weight)
    ny = 6  # load factor along body y
    nz = 7  # normal load factor, positive up (1 in level flight)
    alpha_dot = 8  # rad/s
    gamma = 9  # flight path angle, rad
    k1 = 10  # thrust availability of engine 1
    k2 = 11  # thrust availability of engine 2


OUTPUT_LABELS = tuple(y.name for y in Y)
N_OUT = len(Y)
