"""A synthetic approach for exercising the vision source without the flight model: the
ideal glidepath with smooth, bounded pose perturbations (sums of sines), sampled at the
control rate.  Used by the benchmark, the figures and the tests until (and beside) the
JSBSim autoland; :func:`fixed_frames` is the fixed set of poses on which the estimator's
accuracy is measured alone (bench/bench_vision.py, tests/test_vision_accuracy.py)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..camera import Pose
from ..seam import AircraftState

STATES = ("x", "y", "h", "theta", "phi", "psi")


@dataclass(frozen=True)
class Perturbation:
    y_m: float = 2.0
    h_m: float = 1.5
    phi_deg: float = 2.0
    theta_deg: float = 1.0
    psi_deg: float = 1.5
    theta0_deg: float = 1.0  # trim pitch on the approach


def glidepath_states(runway, x0: float = 850.0, x1: float = -30.0, speed: float = 50.0, rate_hz: float = 30.0,
                     pert: Perturbation = Perturbation(), phase_seed: int = 0):
    """AircraftState samples from ``x0`` to ``x1`` along the ideal path, perturbed; the phases
    of the sines are zero, or drawn from ``phase_seed``."""
    tan_g = math.tan(math.radians(runway.glidepath_deg))
    py, ph, pphi, ptheta, ppsi = (np.zeros(5) if phase_seed == 0 else
                                  np.random.default_rng(phase_seed).uniform(0.0, 2 * math.pi, 5))
    n = int((x0 - x1) / speed * rate_hz) + 1
    for i in range(n):
        t = i / rate_hz
        x = x0 - speed * t
        h = max(runway.tch_m + x * tan_g, 1.0) + pert.h_m * math.sin(t / 7 + ph)
        phi = pert.phi_deg * math.sin(t / 3 + pphi)
        theta = pert.theta0_deg + pert.theta_deg * math.sin(t / 4 + ptheta)
        dphi, dtheta = pert.phi_deg / 3 * math.cos(t / 3 + pphi), pert.theta_deg / 4 * math.cos(t / 4 + ptheta)
        dpsi = pert.psi_deg / 6 * math.cos(t / 6 + ppsi)
        # the body rates that give these Euler-angle rates (what the gyros read)
        sp, cp = math.sin(math.radians(phi)), math.cos(math.radians(phi))
        st, ct = math.sin(math.radians(theta)), math.cos(math.radians(theta))
        yield AircraftState(t=t, x=x, y=pert.y_m * math.sin(t / 5 + py), h=h, u=speed, v=0.0, w=speed * tan_g,
                            phi=phi, theta=theta, psi=pert.psi_deg * math.sin(t / 6 + ppsi),
                            p=dphi - dpsi * st, q=dtheta * cp + dpsi * sp * ct, r=-dtheta * sp + dpsi * cp * ct)


#: the fixed frame sets: on the ideal path, perturbed about it, and further off it
FRAME_SETS = {"ideal": Perturbation(0.0, 0.0, 0.0, 0.0, 0.0),
              "perturbed": Perturbation(),
              "off-path": Perturbation(y_m=6.0, h_m=4.0, phi_deg=4.0, theta_deg=1.5, psi_deg=3.0)}


def fixed_frames(runway, phases: int = 4, rate_hz: float = 20.0) -> dict[str, list[tuple[float, Pose]]]:
    """(t, pose) sequences from 800 m to -30 m at the control rate, named ``set/phase``: the
    ideal path once, each perturbed set with ``phases`` draws of its sines' phases."""
    out = {}
    for name, pert in FRAME_SETS.items():
        for ph in range(1 if name == "ideal" else phases):
            states = glidepath_states(runway, 800.0, -30.0, rate_hz=rate_hz, pert=pert, phase_seed=ph)
            out[f"{name}/{ph}"] = [(s.t, Pose.from_state(s)) for s in states]
    return out


def fly(source, runway, seed: int = 0, **kw) -> pd.DataFrame:
    """Run ``source`` over the synthetic approach: a table with ``true_*`` and ``est_*`` columns."""
    source.reset(runway, seed)
    rows = []
    for s in glidepath_states(runway, **kw):
        e = source.observe(s)
        row = {"time": s.t, "valid": e.valid, "confidence": e.confidence, "mode": e.extra.get("mode", "")}
        for k in STATES + ("u", "q"):
            row["true_" + k] = getattr(s, k)
            row["est_" + k] = getattr(e, k)
        rows.append(row)
    return pd.DataFrame(rows)
