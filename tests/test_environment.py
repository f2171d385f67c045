"""The environment is pinned (issue 16 case 11): ``constraints.txt`` holds an exact version of every
package ``make venv`` installs, the Makefile's pip installs all take it, and the venv the tests run
in matches it, so a fresh ``make test`` installs the same versions every time."""

from __future__ import annotations

import re
import sys
from importlib.metadata import distributions, version
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONSTRAINTS = ROOT / "constraints.txt"
_PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([0-9][A-Za-z0-9.+!-]*)$")


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def pins() -> dict[str, str]:
    out: dict[str, str] = {}
    for line in CONSTRAINTS.read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        m = _PIN.match(line.strip())
        assert m, f"constraints.txt: {line!r} is not an exact pin name==version"
        assert _norm(m[1]) not in out, f"constraints.txt pins {m[1]} twice"
        out[_norm(m[1])] = m[2]
    return out


def test_constraints_pin_the_versions_that_matter_exactly():
    p = pins()
    assert p["torch"] == "2.13.0"  # the CPU build's "+cpu" left out: the pin takes the build at hand
    assert re.fullmatch(r"5\.\d+\.\d+\.\d+", p["opencv-contrib-python-headless"])  # one exact OpenCV build
    assert p["opencv-python"] == p["opencv-contrib-python-headless"]  # vot-toolkit's, laid over by make venv
    for name in ("numpy", "safetensors", "click", "dask", "vot-toolkit", "got10k", "pytest", "ruff", "mypy", "pip"):
        assert name in p, f"{name} is not pinned"
    assert "caftrack" not in p


def test_every_pip_install_of_the_makefile_takes_the_constraints():
    text = (ROOT / "Makefile").read_text().replace("\\\n", " ")
    assert "CONSTRAINTS := constraints.txt" in text
    assert "PIP    := $(PY) -m pip install --quiet -c $(CONSTRAINTS)" in text
    installs = [ln for ln in text.splitlines() if re.search(r"-m pip install|\$\(PIP\)", ln) and not ln.startswith("#")]
    assert len(installs) >= 4
    for ln in installs:
        assert "$(PIP)" in ln or ln.startswith("PIP "), f"a pip install without the constraints: {ln.strip()}"
    assert re.search(r"^\$\(STAMP\): pyproject.toml \$\(CONSTRAINTS\)$", text, re.M)  # new pins: reinstall


def test_the_venv_the_tests_run_in_matches_the_constraints():
    if Path(sys.prefix).resolve() != (ROOT / ".venv").resolve():
        pytest.skip(f"not the project's .venv (sys.prefix {sys.prefix}): nothing to compare")
    p = pins()
    installed = {_norm(d.metadata["Name"]): d.version for d in distributions()}
    installed.pop("caftrack", None)
    assert "opencv-python" not in installed  # make venv removed vot-toolkit's cv2
    differ = {n: (v, p.get(n)) for n, v in installed.items() if p.get(n) != v.split("+")[0]}
    assert not differ, f"installed versions not in constraints.txt (name: installed, pinned): {differ}"
    assert version("opencv-contrib-python-headless") == p["opencv-contrib-python-headless"]


def test_the_package_says_the_version_pyproject_gives_it():
    """``caftrack.__version__`` (written into every benchmark job's fingerprint and the reports) is
    pyproject.toml's version (0.10 had shipped saying 0.9.0)."""
    import tomllib

    import caftrack

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert caftrack.__version__ == project
