"""Sphinx configuration of the documentation site: ``python -m sphinx -W -b html docs docs/_build/html``."""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import fault_aircraft_env  # noqa: E402

project = "fault-aircraft-env"
author = "The fault-aircraft-env contributors"
copyright = "2026, The fault-aircraft-env contributors"
release = fault_aircraft_env.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",  # the docstrings are numpydoc-style
    "sphinx.ext.mathjax",
]
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 4  # README-style "#section" links resolve within a page
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "generated/*.md"]  # the generated pages are included by the pages that show them
suppress_warnings = [
    "myst.header",  # pages moved from the README start below h1 in places
    "ref.python",  # names re-exported by a package (PolicyError) resolve twice
]

autosummary_generate = True
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
autodoc_typehints = "signature"
autodoc_mock_imports = ["stable_baselines3", "sb3_contrib", "torch", "sbx", "jax", "ray"]
napoleon_numpy_docstring = True
napoleon_google_docstring = False
napoleon_use_rtype = False

html_theme = "furo"
html_title = f"fault-aircraft-env {release}"
autodoc_inherit_docstrings = False  # gymnasium.Env.step is Google-style
