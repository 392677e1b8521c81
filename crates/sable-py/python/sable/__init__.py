"""sable, a discrete element method engine, from Python.

Build a simulation from a scenario (a TOML file, a TOML string or a dict with the keys of the scenario
files), step it, read its state as numpy arrays, steer it from a callback, and run the lecture's
exercises and the convergence study::

    import sable
    sim = sable.Simulation.from_file("examples/settling-column.toml")
    sim.run(steps=1000, callback=lambda s: print(s.time, s.positions[:, 2].mean()), every=100)
    z = sim.positions[:, 2]          # a copy: stays valid whatever the simulation does next
    series = sim.series()            # the columns of series.csv, as numpy arrays

    sable.exercise("free-fall", dt=0.01)   # the numbers of `sable exercise free-fall --json`

SI units throughout (m, s, kg, N, J). See docs/PYTHON.md.
"""

from __future__ import annotations

import json as _json
import os as _os
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

from ._sable import BlowUpError, ScenarioError, Simulation, StateView, __version__, _cli_json, write_pvd

__all__ = [
    "BlowUpError",
    "ScenarioError",
    "Simulation",
    "StateView",
    "VtkSeries",
    "__version__",
    "convergence",
    "exercise",
    "verify",
    "write_pvd",
]


class VtkSeries:
    """A ParaView time series written as a run goes: a callback that writes the particles at each call
    as `particles_<step>.vtp` in `directory` (created if needed) and rewrites `particles.pvd`, the
    collection ParaView opens, as `sable run` does::

        sim.run(callback=sable.VtkSeries("out/column"), every=4000)

    `files` lists the (time, file name) written so far."""

    def __init__(self, directory: Union[str, "_os.PathLike[str]"]):
        self.directory = _os.fspath(directory)
        _os.makedirs(self.directory, exist_ok=True)
        self.files: List[Tuple[float, str]] = []

    def __call__(self, sim: Simulation) -> None:
        name = f"particles_{sim.steps:09d}.vtp"
        sim.write_vtp(_os.path.join(self.directory, name))
        self.files.append((sim.time, name))
        write_pvd(_os.path.join(self.directory, "particles.pvd"), self.files)


def _argv(options: Dict[str, Any]) -> list:
    """Turns keyword arguments into the `sable` command's flags (`fixed_charge=2e-6` is
    `--fixed-charge 2e-6`): floats by their repr, which reads back as the same number."""
    argv = []
    for key, value in options.items():
        if value is None:
            continue
        flag = "--" + key.replace("_", "-")
        if value is True:
            argv.append(flag)
        elif value is False:
            continue
        elif isinstance(value, (list, tuple)):
            argv += [flag, ",".join(_number(v) for v in value)]
        else:
            argv += [flag, _number(value)]
    return argv


def _number(value: Any) -> str:
    if isinstance(value, float):
        return repr(value)
    return str(value)


def exercise(
    name: str,
    scheme: Optional[str] = None,
    dt: Optional[float] = None,
    t_end: Optional[float] = None,
    out: Optional[str] = None,
    **params: Any,
) -> Dict[str, Any]:
    """Runs one of the lecture's exercises and returns its report: the dict `sable exercise NAME --json`
    prints, with the same numbers.

    `name` is one of free-fall, charges, sinking, thomson, swimmer, film-drainage, wet-impact,
    magnetocapillary; `scheme` one scheme's id (default: every scheme, one result each); `dt` and
    `t_end` in s; `out` a directory for the CSV trajectories and the plot. The other keyword
    arguments are the exercise's parameters, named as the command's flags with underscores
    (`fixed_charge=1e-6`, `impact_parameter=0.3`, `added_mass=True`, `frequencies=[1, 2]`).
    Bad input raises ScenarioError with the flag named."""
    argv = ["exercise", name, "--json"] + _argv(dict(scheme=scheme, dt=dt, t_end=t_end, out=out, **params))
    return _json.loads(_cli_json(argv))


def convergence(
    problem: Optional[str] = None,
    scheme: Optional[str] = None,
    dt: Optional[float] = None,
    out: Optional[str] = None,
) -> Union[Dict[str, Any], Sequence[Dict[str, Any]]]:
    """Measures the schemes' orders of convergence and returns what `sable convergence --json` prints:
    one study (a dict) for one problem, a list of them for `problem="all"`."""
    argv = ["convergence", "--json"] + _argv(dict(problem=problem, scheme=scheme, dt=dt, out=out))
    return _json.loads(_cli_json(argv))


def verify(out: Optional[str] = None) -> Dict[str, Any]:
    """Runs the verification suite and returns what `sable verify --json` prints: every case with its
    value, reference and tolerance, and the counts `passed` and `failed` (a failed case does not raise:
    read `failed`)."""
    return _json.loads(_cli_json(["verify", "--json"] + _argv(dict(out=out))))
