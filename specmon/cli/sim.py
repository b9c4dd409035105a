"""``specmon sim``: fly the bundled JSBSim autoland with the monitor attached.

The paper's scenario (KARB 06, 3° glideslope, TCH 20 ft, start at x_far = 2000 m, monitor
on x < 800 m) with ground truth, noisy truth (``--noise y=6.5``) or the vision estimator
(``--vision``) in the loop; prints the verdicts, writes the trace (``--out``, read back by
``specmon check``), the reports and the paper's landing-path figures.

--dy/--dh deviate the approach as the paper does (section IV.C): from x_far down to x0 the
controllers track the glideslope shifted by (dy, dh), then the original one, so the
aircraft reaches x0 deviated; --deviation start moves the start point alone (the original
glideslope is tracked from x_far, and the deviation is gone long before x0). The deviation
actually measured at x0 is printed and kept in the trace's metadata.

With --vision nothing of the simulator's truth reaches the controllers except through an
instrument with its error model (rate gyros, AHRS, GNSS, barometer: specmon.sim.instruments,
each with its source) or a camera frame (30 Hz); --instruments ideal makes them exact, for
comparison only. --camera FIELD=VALUE disturbs the camera (drop_prob=1: a blind camera).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError
from ..units import parse_quantity
from ..report.writer import write_reports
from .common import add_report_options, report_files
from .common import parse_wind as common_wind


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "sim", help="fly the bundled JSBSim autoland (paper's scenario) and monitor it",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runway", default="KARB/06", help="AIRPORT/IDENT (default KARB/06, the paper's)")
    p.add_argument("--aircraft", default="c310",
                   help="JSBSim aircraft (default c310, the Baron 58's stand-in)")
    p.add_argument("--dy", type=float, default=0.0, help="initial lateral deviation at x_far, m (+ left)")
    p.add_argument("--dh", type=float, default=0.0, help="initial height deviation at x_far, m (+ high)")
    p.add_argument("--dpsi", type=float, default=0.0, help="initial heading off the runway's at x_far, deg (+ nose right)")
    p.add_argument("--x-far", type=float, default=2000.0, help="start distance before the threshold, m")
    p.add_argument("--speed", default="50m/s",
                   help="approach speed, the trim speed and u_des (default 50 m/s, the paper's; e.g. 70kt)")
    p.add_argument("--noise", action="append", default=[], metavar="STATE=BOUND",
                   help="bounded noise on a state the controllers read (x y h u theta phi psi q); "
                        "BOUND in m, m/s, deg, or a percentage for x and h (x=15%%); repeatable")
    p.add_argument("--noise-mode", choices=("piecewise", "sampled"), default="piecewise",
                   help="piecewise-constant levels (Breach-like) or a new draw every control step")
    p.add_argument("--noise-hold", type=float, default=1.0, metavar="SECONDS",
                   help="how long each piecewise-constant level holds (default 1 s)")
    p.add_argument("--seed", type=int, default=0, help="noise and turbulence seed (default 0)")
    p.add_argument("--wind", default=None, metavar="DIR/SPEED",
                   help="steady wind from DIR (deg true) at SPEED (kt unless a unit is given: 240/10kt)")
    p.add_argument("--turbulence", choices=("none", "light", "moderate", "severe"), default="none",
                   help="JSBSim's MIL-F-8785C turbulence severity")
    p.add_argument("--deviation", choices=("glideslope", "start"), default="glideslope",
                   help="how --dy/--dh act: glideslope (the paper's: the shifted glideslope down to x0, "
                        "the default) or start (the start point alone)")
    p.add_argument("--vision", action="store_true", help="vision estimator in the loop (sim/vision)")
    p.add_argument("--instruments", choices=("nominal", "ideal"), default="nominal",
                   help="with --vision: the instruments' error models (nominal, the default) or exact "
                        "instruments (ideal, for comparison)")
    p.add_argument("--camera", action="append", default=[], metavar="FIELD=VALUE",
                   help="with --vision: a camera disturbance (blur_px, noise_std, visibility_m, glare, "
                        "brightness, latency_s, drop_prob, misalignment_roll/pitch/yaw); repeatable")
    p.add_argument("--spec", default="paper", help="specification file or bundled name (default paper)")
    p.add_argument("--vso", default=None, help="V_so (default: the aircraft profile's; c310: the Baron 58's 74.8 kt)")
    p.add_argument("--timeout", type=float, default=150.0, help="simulated seconds before giving up")
    p.add_argument("--stop-on-violation", action="store_true",
                   help="stop the run as soon as the online monitor sees Φ violated")
    p.add_argument("--out", type=Path, default=None, metavar="TRACE.csv", help="write the run's trace")
    p.add_argument("--figures", type=Path, default=None, metavar="DIR",
                   help="write the landing-path figures (vertical and horizontal planes)")
    add_report_options(p)
    p.add_argument("--replay", type=Path, default=None, metavar="CEX.csv",
                   help="fly a falsification counterexample (specmon falsify) again and check that its trace "
                        "is the same byte for byte (--out writes the new one); exit 4 if it differs")
    return p


def parse_wind(text: str | None, turbulence: str = "none"):
    """The simulated wind from ``--wind`` (the command line's one wind grammar) and ``--turbulence``."""
    from specmon.sim.airframe import Wind

    if not text:
        return Wind(turbulence=turbulence)
    direction, speed = common_wind(text)
    return Wind(direction_deg=direction, speed_ms=speed, turbulence=turbulence)


def state_source(args):
    from specmon.sim.noise import NoisySource, parse_noise
    from specmon.sim.seam import TruthSource

    bounds = parse_noise(args.noise)
    if not args.vision and (args.camera or args.instruments != "nominal"):
        raise InputError("--camera and --instruments are for the vision loop: add --vision",
                         "--camera" if args.camera else "--instruments")
    if args.vision:
        if bounds:
            raise InputError("cannot be combined with --noise (noise perturbs the truth, not the estimate)", "--vision")
        from specmon.sim.falsify.evaluate import instruments_of, vision_source
        from specmon.sim.falsify.space import CAMERA_PARAMS

        camera = {}
        for item in args.camera:
            name, sep, value = item.partition("=")
            name = name.strip()
            if not sep or name not in CAMERA_PARAMS:
                raise InputError(f"expected FIELD=VALUE with FIELD one of {', '.join(CAMERA_PARAMS)}, got {item!r}",
                                 "--camera")
            try:
                camera[name] = float(value)
            except ValueError:
                raise InputError(f"{name}: {value!r} is not a number", "--camera") from None
        return vision_source(camera, instruments_of({"instruments": args.instruments}))
    if bounds:
        return NoisySource(bounds, mode=args.noise_mode, hold_s=args.noise_hold)
    return TruthSource()


def _online_hook(spec, values, stop: bool):
    """The online monitor as a hook, when ``specmon.online`` is there."""
    try:
        from ..online import OnlineMonitor
    except ImportError:
        if stop:
            raise InputError("--stop-on-violation needs the online monitor (specmon.online), "
                             "which is not available", "--stop-on-violation") from None
        return None
    from specmon.sim.hooks import MonitorHook

    return MonitorHook(OnlineMonitor(spec, values), stop_on_violation=stop)


def run(args) -> int:
    from specmon.sim.airframe import TrimError
    from specmon.sim.judge import check, vso_of
    from specmon.sim.runner import Scenario, run_approach

    from ..spec import load_spec

    if args.replay:
        from .falsify import run_replay

        return run_replay(args.replay, args.out)
    spec = load_spec(args.spec)
    try:
        vso = parse_quantity(args.vso, default_unit="kt") if args.vso else vso_of(args.aircraft)
    except ValueError as exc:
        raise InputError(str(exc), "--vso") from None
    values = spec.values({"V_so": vso})
    h_f = values.get("h_f", 5.0)
    try:
        speed = parse_quantity(args.speed, default_unit="m/s")
    except ValueError as exc:
        raise InputError(str(exc), "--speed") from None
    if not 5.0 <= speed <= 150.0:
        raise InputError(f"approach speed must be 5..150 m/s, got {speed:.1f} m/s", "--speed")
    if not 0.0 < args.x_far <= 20000.0:
        raise InputError(f"x_far must be in (0, 20000] m, got {args.x_far:g}", "--x-far")
    scenario = Scenario(runway=args.runway, aircraft=args.aircraft, x_far=args.x_far, dy=args.dy, speed_ms=speed,
                        dh=args.dh, dpsi=args.dpsi, deviation=args.deviation, seed=args.seed,
                        wind=parse_wind(args.wind, args.turbulence), timeout_s=args.timeout, h_f=h_f)
    source = state_source(args)
    hooks = []
    online = _online_hook(spec, values, args.stop_on_violation)
    if online is not None:
        hooks.append(online)
    try:
        result = run_approach(scenario, source=source, hooks=hooks, keep_samples=False)
    except TrimError as exc:
        raise InputError(str(exc), "--aircraft") from None
    trace = result.trace
    inside = trace["x"] < scenario.x0
    if not inside.any():
        raise InputError(f"the run stopped ({result.stop_reason} at {result.sim_s:.1f} s, x = "
                         f"{trace['x'][-1]:.0f} m) before the monitored window x < {scenario.x0:g} m: "
                         f"nothing to judge", "specmon sim")
    flight = check(trace, spec, vso if args.vso else None)  # None: the profile, named in the report
    if flight.error:
        raise InputError(flight.error, trace.source)
    verdicts = flight.approaches[0].verdicts
    flight.approaches[0].notes.insert(0, (
        f"simulated: {scenario.aircraft}{' (the Baron 58 stand-in)' if scenario.aircraft == 'c310' else ''}, "
        f"{speed:.1f} m/s approach, source {getattr(source, 'label', source.name)}, "
        f"stop: {result.stop_reason}, {result.sim_s:.1f} s simulated in {result.wall_s:.2f} s"))
    _print(flight, verdicts, result, online)
    for line in run_notes(trace):
        print(line)
    if args.out:
        trace.to_csv(args.out)
    if args.figures:
        from specmon.sim.figures import landing_path_figures

        for path in landing_path_figures(trace, args.figures, spec_values=values):
            print(f"figure: {path}")
    write_reports([flight], report_files(args), spec)  # the same reports as `specmon check` writes
    return 1 if any(v.status == "violated" for v in verdicts) else 0


def run_notes(trace) -> list[str]:
    """What a reader of a simulated run needs beside the verdicts: the deviation at x0 and,
    with vision in the loop, the camera, the instruments and every stretch without an estimate."""
    meta = trace.meta
    out = []
    dev = meta.get("deviation_at_x0")
    if dev:
        out.append(f"deviation at x0 (first sample below {meta.get('window_from_x', 800):g} m): y {dev['y']:+.2f} m, "
                   f"h {dev['h']:+.2f} m from the glideslope ({meta['scenario'].get('deviation', 'glideslope')} "
                   f"procedure, dy {meta['scenario']['dy']:g} m, dh {meta['scenario']['dh']:g} m)")
    src = meta.get("state_source", {})
    if "frames" in src:
        rate = src.get("camera_rate_hz")
        out.append(f"camera: {src['frame_rate_hz']:g} Hz configured, "
                   + (f"{rate:.1f} Hz measured, " if rate else "")
                   + f"{src['frames'] + src['frames_dropped']} frames after the hand-over: "
                   f"{src['frames_with_pose']} with a pose, {src['frames_invalid']} without, "
                   f"{src['frames_dropped']} dropped")
        ins = src.get("instruments", {})
        err = src.get("instrument_errors", {})
        if ins.get("grade") == "ideal":
            out.append("instruments: IDEAL (exact gyros, AHRS, GNSS, barometer): a comparison, not the aircraft")
        elif err:
            out.append("instruments: nominal (specmon.sim.instruments); this run's errors: gyro bias "
                       + "/".join(f"{v:+.3f}" for v in err["gyro_bias_dps"]) + " °/s, AHRS "
                       + "/".join(f"{v:+.2f}" for v in err["ahrs_error_deg"]) + " ° at the hand-over, GNSS "
                       + "/".join(f"{v:+.1f}" for v in err["gnss_error_m"])
                       + f" m, barometer {err['baro_bias_m']:+.2f} m (learnt: {src.get('baro_bias_estimate_m', float('nan')):+.2f} m)")
    gaps = meta.get("without_estimate") or []
    if "frames" in src:
        if gaps:
            total = sum(g["duration_s"] for g in gaps)
            shown = ", ".join(f"t {g['t_start']:.2f}-{g['t_end']:.2f} s (x {g['x_start']:.0f} to {g['x_end']:.0f} m)"
                              for g in gaps[:6])
            out.append(f"no estimate in the window: {len(gaps)} stretch(es), {total:.2f} s in all: {shown}"
                       + (f", and {len(gaps) - 6} more" if len(gaps) > 6 else ""))
        else:
            out.append("no estimate in the window: never (every sample had a valid estimate)")
    return out


def _print(flight, verdicts, result, online) -> None:
    from ..report.terminal import render_flight

    render_flight(flight)
    print(flight.approaches[0].notes[0])
    if online is not None and online.verdicts:
        live = {v.id: v.status for v in online.verdicts}
        same = all(live.get(v.id) == v.status for v in verdicts)
        decided = ", ".join(f"{c.id} {c.status} at x = {c.x:.0f} m" for c in online.decided) or "nothing decided"
        print(f"online monitor (hook, {online.fed} samples): Φ {live.get('phi')}; {decided}; "
              f"{'agrees with' if same else 'DIFFERS from'} the offline check")
