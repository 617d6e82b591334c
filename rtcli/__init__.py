"""rtcli: teach-and-replay and adaptive control of a rotation-translation robot, in simulation.

The command line is `rtcli`; the same workflow from Python is this namespace (the modules
of `rtcli.api`, imported on first use so that `import rtcli` and `rtcli --help` stay
fast)::

    import rtcli
    run = rtcli.replay(load=50, adaptive=True)   # the paper's four-wave path, 50 kg
    print(run.rms)                               # per axis, rad or m
    run.plot().savefig("errors.png")

`__all__` is the public surface: a name leaves it, or a signature in it changes, only with
`__version__` (tests/api_surface.json records both).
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
    from rtcli.core.control.parameters import PARAMETER_NAMES, PARAMETER_UNITS
    from rtcli.core.control.replay import (
        ReplaySettings as ReplaySettings,
    )
    from rtcli.core.errors import DivergedError as DivergedError
    from rtcli.core.errors import InvalidInputError as InvalidInputError
    from rtcli.core.errors import LimitViolation as LimitViolation
    from rtcli.core.errors import RtcliError as RtcliError
    from rtcli.core.errors import ThresholdError as ThresholdError
    from rtcli.core.errors import UsageError as UsageError
    from rtcli.io.profile_yaml import (
        LoadedProfile as LoadedProfile,
    )

_EXPORTS: dict[str, str] = {
    "plot": "rtcli.api.figures",
    "save_figure": "rtcli.api.figures",
    "load_profile": "rtcli.api.inputs",
    "read": "rtcli.api.inputs",
    "read_path": "rtcli.api.inputs",
    "skew_sine": "rtcli.api.inputs",
    "Inspection": "rtcli.api.inspection",
    "inspect": "rtcli.api.inspection",
    "Margins": "rtcli.api.models",
    "Modes": "rtcli.api.models",
    "margins": "rtcli.api.models",
    "modes": "rtcli.api.models",
    "profile_figures": "rtcli.api.models",
    "write": "rtcli.api.outputs",
    "feedforward": "rtcli.api.replaying",
    "replay": "rtcli.api.replaying",
    "replays": "rtcli.api.replaying",
    "Check": "rtcli.api.reports",
    "Comparison": "rtcli.api.reports",
    "Report": "rtcli.api.reports",
    "Threshold": "rtcli.api.reports",
    "compare": "rtcli.api.reports",
    "report": "rtcli.api.reports",
    "AXES": "rtcli.api.results",
    "NominalPath": "rtcli.api.results",
    "Run": "rtcli.api.results",
    "TeachSession": "rtcli.api.results",
    "Voltages": "rtcli.api.results",
    "MissedPointsError": "rtcli.api.teaching",
    "teach": "rtcli.api.teaching",
    "DivergedError": "rtcli.core.errors",
    "InvalidInputError": "rtcli.core.errors",
    "LimitViolation": "rtcli.core.errors",
    "RtcliError": "rtcli.core.errors",
    "ThresholdError": "rtcli.core.errors",
    "UsageError": "rtcli.core.errors",
    "ReplaySettings": "rtcli.core.control.replay",
    "PARAMETER_NAMES": "rtcli.core.control.parameters",
    "PARAMETER_UNITS": "rtcli.core.control.parameters",
    "LoadedProfile": "rtcli.io.profile_yaml",
    "sweep": "rtcli.api.sweeps",
    "Sweep": "rtcli.api.sweep_result",
    "read_sweep": "rtcli.api.sweep_result",
    "SweepComparison": "rtcli.api.sweep_reports",
    "SweepReport": "rtcli.api.sweep_reports",
    "compare_sweeps": "rtcli.api.sweep_reports",
    "report_sweep": "rtcli.api.sweep_reports",
    "Study": "rtcli.api.study",
    "study_paper": "rtcli.api.study",
    "write_study": "rtcli.api.study",
}
"""Public name → the module that defines it."""

__all__ = [
    "AXES",
    "PARAMETER_NAMES",
    "PARAMETER_UNITS",
    "Check",
    "Comparison",
    "DivergedError",
    "Inspection",
    "InvalidInputError",
    "LimitViolation",
    "LoadedProfile",
    "Margins",
    "MissedPointsError",
    "Modes",
    "NominalPath",
    "ReplaySettings",
    "Report",
    "RtcliError",
    "Run",
    "Study",
    "Sweep",
    "SweepComparison",
    "SweepReport",
    "TeachSession",
    "Threshold",
    "ThresholdError",
    "UsageError",
    "Voltages",
    "compare",
    "compare_sweeps",
    "feedforward",
    "inspect",
    "load_profile",
    "margins",
    "modes",
    "plot",
    "profile_figures",
    "read",
    "read_path",
    "read_sweep",
    "replay",
    "replays",
    "report",
    "report_sweep",
    "save_figure",
    "skew_sine",
    "study_paper",
    "sweep",
    "teach",
    "write",
    "write_study",
]


def __getattr__(name: str) -> Any:
    """A public name, imported from its module on first use."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'rtcli' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
