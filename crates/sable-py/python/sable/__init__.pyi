"""Type stubs of the package `sable` (see _sable.pyi for the extension's classes)."""

from typing import Any, Dict, Optional, Sequence, Union

from ._sable import BlowUpError as BlowUpError
from ._sable import ScenarioError as ScenarioError
from ._sable import Simulation as Simulation
from ._sable import StateView as StateView
from ._sable import __version__ as __version__

__all__ = ["BlowUpError", "ScenarioError", "Simulation", "StateView", "__version__", "convergence", "exercise", "verify"]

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
