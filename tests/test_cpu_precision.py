"""The precision ``auto`` chooses per CPU (the CPU check mocked), the caps of an emulated AVX2 run,
the one-line warning of a forced bfloat16 without units, and where the choice is shown."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from caftrack import CAFConfig, CAFTracker
from caftrack.foundation import cpu
from caftrack.presets import settings as preset_settings


@pytest.fixture
def units(monkeypatch):
    """Set what the CPU says of its bfloat16 units; clear the caps and the warnings already given."""
    for k in ("ATEN_CPU_CAPABILITY", "ONEDNN_MAX_CPU_ISA", "DNNL_MAX_CPU_ISA"):
        monkeypatch.delenv(k, raising=False)
    monkeypatch.setattr(cpu, "_said", set())

    def have(flag: bool) -> None:
        monkeypatch.setattr(cpu, "_cpu_has_bfloat16_units", lambda: flag)

    return have


def test_auto_is_bfloat16_only_with_units_in_use(units, monkeypatch):
    units(True)
    assert cpu.bfloat16_is_native() and cpu.resolve_precision("auto") == "bfloat16"
    for key, value in (("ONEDNN_MAX_CPU_ISA", "AVX2"), ("ONEDNN_MAX_CPU_ISA", "avx512_core"),
                       ("DNNL_MAX_CPU_ISA", "AVX2"), ("ATEN_CPU_CAPABILITY", "avx2"),
                       ("ATEN_CPU_CAPABILITY", "default")):
        monkeypatch.setenv(key, value)
        assert cpu.capped_below_bfloat16() == f"{key}={value}"
        assert cpu.resolve_precision("auto") == "float32"
        monkeypatch.delenv(key)
    for key, value in (("ONEDNN_MAX_CPU_ISA", "AVX512_CORE_BF16"), ("ONEDNN_MAX_CPU_ISA", "AVX512_CORE_AMX"),
                       ("ONEDNN_MAX_CPU_ISA", "ALL"), ("ATEN_CPU_CAPABILITY", "avx512")):
        monkeypatch.setenv(key, value)
        assert cpu.capped_below_bfloat16() is None and cpu.resolve_precision("auto") == "bfloat16"
        monkeypatch.delenv(key)
    units(False)
    assert not cpu.bfloat16_is_native() and cpu.resolve_precision("auto") == "float32"
    # an explicit value is kept whatever the CPU
    assert cpu.resolve_precision("bfloat16") == "bfloat16" and cpu.resolve_precision("float32") == "float32"


def test_the_default_preset_runs_float32_without_units_and_says_so(units, caplog):
    plus = preset_settings("caf-plus")
    assert plus["autoencoder.precision"] == plus["autoencoder.tune_precision"] == "auto"
    units(False)
    with caplog.at_level(logging.WARNING, logger="caftrack"):
        tracker = CAFTracker(CAFConfig.plus())
    assert not caplog.records  # auto on a CPU without units: float32, nothing to warn about
    assert tracker.settings_in_force() == {"autoencoder.precision": "float32 (auto)",
                                           "autoencoder.tune_precision": "float32 (auto)"}
    frame = np.random.default_rng(0).integers(0, 255, (90, 120, 3), dtype=np.uint8)
    tracker.init(frame, (30.0, 30.0, 24.0, 24.0))
    encoders = [c for c in tracker._classifiers if c.name in ("gray", "gradient")]
    assert [(c.precision, c.tune_precision) for c in encoders] == [("float32", "float32")] * 2
    units(True)
    tracker = CAFTracker(CAFConfig.plus())
    assert tracker.settings_in_force()["autoencoder.precision"] == "bfloat16 (auto)"
    assert CAFTracker(CAFConfig()).settings_in_force() == {}  # caf: float32 given, nothing resolved


def test_forced_bfloat16_without_units_warns_once_in_one_line(units, caplog):
    units(False)
    with caplog.at_level(logging.WARNING, logger="caftrack"):
        CAFTracker(CAFConfig().replace(autoencoder__precision="bfloat16"))
        CAFTracker(CAFConfig().replace(autoencoder__tune_precision="bfloat16"))
    records = [r for r in caplog.records if r.name == "caftrack"]
    assert len(records) == 1  # once per process
    text = records[0].getMessage()
    assert "\n" not in text and "bfloat16 is emulated here" in text and "auto" in text
    units(True)
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="caftrack"):
        CAFTracker(CAFConfig().replace(autoencoder__precision="bfloat16"))
    assert not caplog.records


def test_forced_bfloat16_warning_names_the_cap(units, monkeypatch, caplog):
    units(True)
    monkeypatch.setenv("ONEDNN_MAX_CPU_ISA", "AVX2")
    with caplog.at_level(logging.WARNING, logger="caftrack"):
        CAFTracker(CAFConfig().replace(autoencoder__precision="bfloat16"))
    assert "ONEDNN_MAX_CPU_ISA=AVX2" in caplog.records[0].getMessage()


def test_features_line_names_the_cpu_and_the_caps(units, monkeypatch):
    units(False)
    monkeypatch.setenv("ATEN_CPU_CAPABILITY", "avx2")
    line = cpu.features_line()
    assert "\n" not in line and "caps: ATEN_CPU_CAPABILITY=avx2" in line
    assert "bfloat16 units in use: no (precision auto = float32)" in line
