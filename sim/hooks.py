"""The runtime-verification hook API: a run hands every control step to its hooks.

A hook is any callable ``hook(sample) -> None | bool | str``; a truthy return stops the run
(a string is the reason recorded in :attr:`RunResult.stop_reason`, ``hook:REASON``).  A
hook may also have ``start(info: dict)`` (called before the first sample) and
``finish(result)`` (after the last one).  The online monitor is one hook
(:class:`MonitorHook`); the falsifier uses the early stop to save simulated time.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Protocol

from specmon import signals as S
from specmon.verdict import VIOLATED

from .controllers import Commands
from .seam import AircraftState


@dataclass(frozen=True)
class Sample:
    """One control step: the truth, what the controllers saw, what they commanded."""

    index: int
    t: float
    truth: AircraftState
    seen: AircraftState
    commands: Commands
    in_window: bool  # x < x0: the monitored final approach

    def signals(self) -> dict[str, float]:
        """The truth under the signal names of :mod:`specmon.signals` (the monitor's input).

        u, v, w are body-frame velocities (the paper's, ``velocity_basis = "body"``); psi is
        the true heading, as in a trace.
        """
        s = self.truth
        return {
            S.TIME: s.t, S.X: s.x, S.Y: s.y, S.H: s.h, S.U: s.u, S.V: s.v, S.W: s.w,
            S.PHI: s.phi, S.THETA: s.theta, S.PSI: s.extra.get("psi_true", s.psi),
            S.P: s.p, S.Q: s.q, S.R: s.r,
        }


class Hook(Protocol):
    def __call__(self, sample: Sample) -> None | bool | str: ...


def stop_reason(value: Any, hook: Callable) -> str | None:
    if not value:
        return None
    if isinstance(value, str):
        return f"hook:{value}"
    return f"hook:{getattr(hook, 'name', type(hook).__name__)}"


class MonitorHook:
    """Feeds an online monitor (:class:`specmon.online.OnlineMonitor`) inside the window.

    ``monitor.update(dict)`` receives the truth under the signal names of
    :mod:`specmon.signals` for every sample with x < x0; its answer (robustness intervals
    and verdicts, an ``OnlineStatus``) is kept as :attr:`last`.  With ``stop_on_violation``
    the run stops as soon as the monitor's verdict on ``spec_id`` (Φ by default) is
    violated.  At the end of the run ``monitor.finish(open_end)`` gives the final verdicts
    (:attr:`verdicts`), open when the run stopped before h <= h_f.
    """

    name = "monitor"

    def __init__(self, monitor, stop_on_violation: bool = False, spec_id: str = "phi",
                 is_violated: Callable[[Any], bool] | None = None):
        self.monitor = monitor
        self.stop_on_violation = stop_on_violation
        self.spec_id = spec_id
        self.is_violated = is_violated or self._violated
        self.last: Any = None
        self.fed = 0
        self.verdicts = None
        self.decided: list = []  # the monitor's Change records, in the order they came

    def _violated(self, output: Any) -> bool:
        if hasattr(output, "status") and callable(output.status):
            return output.status(self.spec_id) == VIOLATED
        return _violated(output)

    def __call__(self, sample: Sample):
        if not sample.in_window:
            return None
        self.last = self.monitor.update(sample.signals())
        self.fed += 1
        self.decided.extend(getattr(self.last, "changes", ()) or ())
        if self.stop_on_violation and self.is_violated(self.last):
            return "violated"
        return None

    def finish(self, result) -> None:
        finish = getattr(self.monitor, "finish", None)
        if callable(finish) and self.fed:
            self.verdicts = finish(open_end=result.stop_reason not in ("h<=h_f", "touchdown"))


def _violated(output: Any) -> bool:
    """Duck-typed reading of an online monitor's answer: a verdict 'violated' anywhere."""
    if output is None:
        return False
    if isinstance(output, str):
        return output == VIOLATED
    if isinstance(output, dict):
        if "verdict" in output:
            return _violated(output["verdict"])
        return any(_violated(v) for v in output.values())
    if isinstance(output, (list, tuple)):
        return any(_violated(v) for v in output)
    for attr in ("verdict", "status"):
        if hasattr(output, attr):
            return _violated(getattr(output, attr))
    if hasattr(output, "upper"):  # a robustness interval [lower, upper]
        return output.upper < 0
    return False


class Recorder:
    """Keeps every sample (tests, figures)."""

    name = "recorder"

    def __init__(self):
        self.samples: list[Sample] = []

    def __call__(self, sample: Sample):
        self.samples.append(sample)
