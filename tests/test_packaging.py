"""The wheel installs one top-level name, so that no other project can overwrite a part of it:
``pip install openai-agents`` once replaced its ``agents/__init__.py``, and Hugging Face's
``evaluate`` shadowed its ``evaluate`` module."""

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]


@pytest.mark.slow
def test_the_wheel_installs_only_fault_aircraft_env(tmp_path):
    had_build = (ROOT / "build").exists()
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "-q",
            "-w",
            str(tmp_path),
            str(ROOT),
        ],
        check=True,
        capture_output=True,
    )
    if not had_build:  # setuptools builds in the source tree: leave the checkout as it was
        shutil.rmtree(ROOT / "build", ignore_errors=True)
    (wheel,) = tmp_path.glob("fault_aircraft_env-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    top = {n.split("/", 1)[0] for n in names if not n.split("/", 1)[0].endswith(".dist-info")}
    assert top == {"fault_aircraft_env"}
    assert "fault_aircraft_env/agents/hyperparams/sac.yml" in names and "fault_aircraft_env/baselines/lqr.py" in names
    assert "fault_aircraft_env/data/wing_tip_loss.json" in names  # the damage model's table
    assert "fault_aircraft_env/agents/zoo/manifest.json" in names
    assert not any("/zoo/" in n and n.endswith(".zip") for n in names)  # the zoo's models stay in the repository


def test_projects_named_agents_and_evaluate_do_not_shadow_the_package(tmp_path):
    """Packages called ``agents`` and ``evaluate`` first on the path, as openai-agents and
    Hugging Face's evaluate install them: the benchmark's own modules still load and run."""
    for name in ("agents", "evaluate"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "__init__.py").write_text("raise ImportError('another project')\n")
    code = (
        "import fault_aircraft_env.agents.loading, fault_aircraft_env.baselines\n"
        "from fault_aircraft_env.agents.evaluate_cli import main\n"
        "raise SystemExit(main(['--policy', 'lqr', '--episodes', '1', '--no-progress']))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "lqr" in out.stdout
