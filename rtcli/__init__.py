"""rtcli: teach-and-replay and adaptive control of a rotation-translation robot, in simulation.

The command line is `rtcli`; the same workflow from Python is this namespace (the modules
of `rtcli.api`, imported on first use so that `import rtcli` and `rtcli --help` stay
fast)::

    import rtcli
    run = rtcli.replay(load=50, adaptive=True)   # the paper's four-wave path, 50 kg
    print(run.rms)                               # per axis, rad or m
    run.plot().savefig("errors.png")

`__all__` is the public surface, listed once: the imports under ``TYPE_CHECKING`` below,
which type checkers read and which `__getattr__` reads from this file on first use. A name
leaves it, or a signature in it changes, only with `__version__` (tests/api_surface.json
records both).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.4.0"

if TYPE_CHECKING:
    from rtcli.api.figures import plot as plot
    from rtcli.api.figures import save_figure as save_figure
    from rtcli.api.inputs import load_profile as load_profile
    from rtcli.api.inputs import read as read
    from rtcli.api.inputs import read_path as read_path
    from rtcli.api.inputs import skew_sine as skew_sine
    from rtcli.api.inspection import Inspection as Inspection
    from rtcli.api.inspection import inspect as inspect
    from rtcli.api.learning import Learnt as Learnt
    from rtcli.api.learning import learn as learn
    from rtcli.api.models import Margins as Margins
    from rtcli.api.models import Modes as Modes
    from rtcli.api.models import margins as margins
    from rtcli.api.models import modes as modes
    from rtcli.api.models import profile_figures as profile_figures
    from rtcli.api.outputs import (
        write as write,
    )
    from rtcli.api.replaying import feedforward as feedforward
    from rtcli.api.replaying import replay as replay
    from rtcli.api.replaying import replays as replays
    from rtcli.api.reports import Check as Check
    from rtcli.api.reports import Comparison as Comparison
    from rtcli.api.reports import Report as Report
    from rtcli.api.reports import Threshold as Threshold
    from rtcli.api.reports import compare as compare
    from rtcli.api.reports import report as report
    from rtcli.api.results import AXES as AXES
    from rtcli.api.results import NominalPath as NominalPath
    from rtcli.api.results import Run as Run
    from rtcli.api.results import TeachSession as TeachSession
    from rtcli.api.results import Voltages as Voltages
    from rtcli.api.study import Study as Study
    from rtcli.api.study import study_paper as study_paper
    from rtcli.api.study import write_study as write_study
    from rtcli.api.sweep_reports import SweepComparison as SweepComparison
    from rtcli.api.sweep_reports import SweepReport as SweepReport
    from rtcli.api.sweep_reports import compare_sweeps as compare_sweeps
    from rtcli.api.sweep_reports import report_sweep as report_sweep
    from rtcli.api.sweep_result import Sweep as Sweep
    from rtcli.api.sweep_result import read_sweep as read_sweep
    from rtcli.api.sweeps import sweep as sweep
    from rtcli.api.teaching import MissedPointsError as MissedPointsError
    from rtcli.api.teaching import teach as teach
    from rtcli.core.control.parameters import PARAMETER_NAMES as PARAMETER_NAMES
    from rtcli.core.control.parameters import PARAMETER_UNITS as PARAMETER_UNITS
    from rtcli.core.control.replay import (
        ReplaySettings as ReplaySettings,
    )
    from rtcli.core.errors import ArgumentError as ArgumentError
    from rtcli.core.errors import ArgumentTypeError as ArgumentTypeError
    from rtcli.core.errors import DivergedError as DivergedError
    from rtcli.core.errors import InvalidInputError as InvalidInputError
    from rtcli.core.errors import LimitViolation as LimitViolation
    from rtcli.core.errors import RtcliError as RtcliError
    from rtcli.core.errors import ThresholdError as ThresholdError
    from rtcli.core.errors import UsageError as UsageError
    from rtcli.io.profile_yaml import (
        LoadedProfile as LoadedProfile,
    )


def _exports() -> dict[str, str]:
    """Public name → the module that defines it: the imports above, read from this file
    (so that the names are listed once, where type checkers see them)."""
    import ast
    from pathlib import Path

    tree = ast.parse(Path(__file__).read_text(encoding="utf-8"))
    block = next(
        n for n in tree.body if isinstance(n, ast.If) and ast.unparse(n.test) == "TYPE_CHECKING"
    )
    return {
        alias.name: node.module
        for node in block.body
        if isinstance(node, ast.ImportFrom) and node.module
        for alias in node.names
    }


def __getattr__(name: str) -> Any:
    """A public name, imported from its module on first use (and `__all__`, `_EXPORTS`:
    the names, from the imports above)."""
    if name in ("_EXPORTS", "__all__"):
        exports = _exports()
        globals().update(_EXPORTS=exports, __all__=sorted(exports))
        return globals()[name]
    module = __getattr__("_EXPORTS").get(name)
    if module is None:
        raise AttributeError(f"module 'rtcli' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__getattr__("__all__")})
