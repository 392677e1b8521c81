"""The exercises and the convergence study from Python give the `sable` command's JSON, number for number."""

import json

import pytest

import sable
from conftest import run_cli


def test_free_fall_gives_the_command_s_json_exactly(sable_bin):
    cli = json.loads(run_cli(sable_bin, "exercise", "free-fall", "--json").stdout)
    py = sable.exercise("free-fall")
    assert py == cli
    # Every scheme, with the exact solution beside it (the dict holds numbers, not strings).
    assert [r["scheme"] for r in py["results"]] == ["euler", "trapezoid", "leapfrog-kdk", "leapfrog-dkd", "yoshida4"]
    leapfrog = py["results"][3]
    assert abs(leapfrog["z"] - leapfrog["z_exact"]) < 1e-12


def test_parameters_are_the_command_s_flags(sable_bin):
    cli = json.loads(
        run_cli(sable_bin, "exercise", "free-fall", "--json", "--dt", "0.003", "--z0", "2.5", "--v0", "1.25").stdout
    )
    assert sable.exercise("free-fall", dt=0.003, z0=2.5, v0=1.25) == cli
    cli = json.loads(
        run_cli(sable_bin, "exercise", "sinking", "--json", "--scheme", "euler", "--added-mass", "--radius", "2e-3").stdout
    )
    py = sable.exercise("sinking", scheme="euler", added_mass=True, radius=2e-3)
    assert py == cli and py["tau"] > 0 and len(py["results"]) == 1
    cli = json.loads(run_cli(sable_bin, "exercise", "charges", "--json", "--impact-parameter", "0.3").stdout)
    assert sable.exercise("charges", impact_parameter=0.3) == cli


def test_convergence_gives_the_command_s_json(sable_bin):
    cli = json.loads(run_cli(sable_bin, "convergence", "--problem", "free-fall", "--json").stdout)
    py = sable.convergence(problem="free-fall")
    assert py == cli
    orders = {r["scheme"]: r["observed_order"] for r in py["results"]}
    assert abs(orders["euler"] - 1.0) < 0.05


def test_bad_arguments_raise_with_the_flag_named():
    with pytest.raises(sable.ScenarioError, match="--z00"):
        sable.exercise("free-fall", z00=1.0)
    with pytest.raises(sable.ScenarioError, match="dt"):
        sable.exercise("free-fall", dt=-1.0)
    with pytest.raises(sable.ScenarioError, match="free-falling"):
        sable.exercise("free-falling")


def test_verify_returns_the_suite_s_report():
    report = sable.verify()
    assert report["failed"] == 0 and report["passed"] == len(report["cases"]) > 60
    assert all(c["pass"] for c in report["cases"])
