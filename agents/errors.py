"""The errors of the agents' files. A leaf module."""

from __future__ import annotations

from fault_aircraft_env.baselines import PolicyError

__all__ = ["ConfigError"]


class ConfigError(PolicyError):
    """A run's ``config.json`` or ``normalization.json``, a zoo manifest or a model file that
    does not read as what it claims to be; the message names the file and the bad value.
    (A :class:`PolicyError` too, so that code catching those still catches it.)"""
