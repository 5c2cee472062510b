"""``lqr_gym.rl.provenance``: the machine/version record and its per-table summary."""

from __future__ import annotations

import platform

import scipy

from lqr_gym.rl.provenance import PACKAGES, describe, environment_counts, environment_info


def test_environment_info_matches_the_interpreter_and_modules() -> None:
    info = environment_info()
    assert set(info["packages"]) == set(PACKAGES)
    assert info["packages"]["scipy"] == scipy.__version__
    assert info["python"] == platform.python_version() and info["machine"] == platform.machine()
    info["packages"]["scipy"] = "edited"  # a caller's edit must not leak into the next record
    assert environment_info()["packages"]["scipy"] == scipy.__version__


def test_counts_group_rl_units_by_machine_and_leave_analytic_ones_out() -> None:
    a = {"cpu": "CPU A", "python": "3.11.0", "packages": {"numpy": "2.0", "torch": "2.13.0", "numba": None}}
    b = {**a, "cpu": "CPU B"}
    results = [{"kind": "rl", "status": "ok", "environment": a}] * 3 + [
        {"kind": "rl", "status": "ok", "environment": b},
        {"kind": "rl", "status": "ok"},  # written before units recorded it
        {"kind": "rl", "status": "unavailable", "environment": b},
        {"kind": "analytic", "status": "ok", "environment": b},
    ]
    assert describe(a) == "CPU A; Python 3.11.0; numpy 2.0, torch 2.13.0"
    assert environment_counts(results) == [(describe(a), 3), (describe(b), 1), ("not recorded", 1)]
