"""``foundation.openmp_spin``: importing caftrack shortens libgomp's busy-wait (GOMP_SPINCOUNT)
before PyTorch loads it, and leaves a user's choice, or a process that imported torch first, alone."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PROBE = ("import os, sys\n{before}import caftrack\nfrom caftrack.foundation.openmp_spin import shorten_openmp_spin\n"
         "print(os.environ.get('GOMP_SPINCOUNT', 'unset'), shorten_openmp_spin())\n"
         "import torch\n")  # torch then loads libgomp with that environment (check=True: it must not fail)


def _probe(env_extra: dict[str, str], before: str = "") -> list[str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("GOMP_SPINCOUNT", "OMP_WAIT_POLICY", "CAFTRACK_OPENMP_TUNING")}
    env.update(env_extra, PYTHONPATH=str(SRC))
    out = subprocess.run([sys.executable, "-c", PROBE.format(before=before)], env=env, capture_output=True,
                         text=True, timeout=120, check=True)
    return out.stdout.split()


def test_importing_caftrack_sets_the_spin_count_before_torch_loads():
    assert _probe({}) == ["20000", "True"]


@pytest.mark.parametrize("env, expected", [
    ({"GOMP_SPINCOUNT": "7"}, "7"),            # the user's value stays
    ({"OMP_WAIT_POLICY": "PASSIVE"}, "unset"),  # the user chose a policy: no count added
    ({"CAFTRACK_OPENMP_TUNING": "0"}, "unset"),
])
def test_a_users_choice_is_left_alone(env, expected):
    assert _probe(env) == [expected, "False"]


def test_too_late_once_torch_is_imported():
    """libgomp reads its environment when torch loads it: setting the count afterwards would be a lie."""
    assert _probe({}, before="import torch\n") == ["unset", "False"]
