"""Type stubs of the package `sable` (see _sable.pyi for the extension's classes)."""

import os
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

from ._sable import BlowUpError as BlowUpError
from ._sable import ScenarioError as ScenarioError
from ._sable import Simulation as Simulation
from ._sable import StateView as StateView
from ._sable import __version__ as __version__
from ._sable import write_pvd as write_pvd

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

def exercise(
    name: str,
    scheme: Optional[str] = None,
    dt: Optional[float] = None,
    t_end: Optional[float] = None,
    out: Optional[str] = None,
    **params: Any,
) -> Dict[str, Any]: ...
def convergence(
    problem: Optional[str] = None,
    scheme: Optional[str] = None,
    dt: Optional[float] = None,
    out: Optional[str] = None,
) -> Union[Dict[str, Any], Sequence[Dict[str, Any]]]: ...
def verify(out: Optional[str] = None) -> Dict[str, Any]: ...

class VtkSeries:
    directory: str
    files: List[Tuple[float, str]]
    def __init__(self, directory: Union[str, os.PathLike[str]]) -> None: ...
    def __call__(self, sim: Simulation) -> None: ...
