import pytest

from fault_aircraft_env.params import default_params
from fault_aircraft_env.trim import trim_normal


@pytest.fixture(scope="session")
def params():
    return default_params()


@pytest.fixture(scope="session")
def normal_trim(params):
    return trim_normal(params)
