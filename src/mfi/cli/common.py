"""What every command shares: the Typer app, the option types, the parsers of option values."""

from __future__ import annotations

import json
import math
import sys
from dataclasses import replace
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.console import Console
from rich.progress import (
    BarColumn,
    Progress,
    SpinnerColumn,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from mfi.controllers import CONTROLLER_BUILDERS, DEFAULT_CONTROLLER
from mfi.disturbances.spec import DisturbanceSpec
from mfi.errors import MfiInputError
from mfi.experiments.basin import default_runs
from mfi.experiments.montecarlo_spec import MonteCarloSpec
from mfi.limits import check_count, check_flights
from mfi.morphology import hover_problems, no_hover_orbit, plausibility_warnings
from mfi.sensing.estimators import ESTIMATORS
from mfi.sensing.suites import SUITES, get_suite

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  rich_markup_mode=None,
                  context_settings={"help_option_names": ["-h", "--help"]},
                  help="mfi: flight simulation and hover control of micromechanical flying "
                       "insects (Schenato, Deng & Sastry 2002).")

PresetOpt = Annotated[str, typer.Option("--preset", help="Preset name (mfi) or path to a "
                                                          "TOML file.")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object on stdout.")]


def _out_dir(value: str | Path) -> Path:
    """Parser of ``--out``: an empty string would silently mean the current directory."""
    if str(value) == "":
        raise typer.BadParameter("must not be empty; give a directory, e.g. --out mfi-out, or "
                                 "--out . for the current directory")
    return Path(value)


OutOpt = Annotated[Path, typer.Option("--out", help="Output directory.", parser=_out_dir,
                                      metavar="DIR")]


def _emit(obj: dict, as_json: bool, lines: list[str]) -> None:
    if as_json:
        sys.stdout.write(json.dumps(obj) + "\n")
    else:
        for line in lines:
            typer.echo(line)


def _model(preset: str, hover: bool = True, **kw):
    """The model of ``--preset``, its implausible values warned on stderr.

    ``hover``: also refuse a preset that cannot hover in the model (no lift, a hover frequency
    below the insects', a supersonic wing tip: :func:`mfi.morphology.hover_problems`; no hover
    orbit for the trim solver: :func:`mfi.morphology.no_hover_orbit`), for the commands that
    fly or trim, before they start; ``mfi forces`` evaluates any wingbeat and ``mfi animate``
    draws a run already flown, and they pass False.
    """

    from mfi.cache import resolve_lift_maximum  # lazy: start-up time
    from mfi.model import default_model  # lazy: start-up time

    model = default_model(preset, **kw)
    warnings, errors = plausibility_warnings(model.preset), []
    if hover:

        from mfi.averaging import lift_fit  # lazy: start-up time

        # the nominal wingbeat (paper eq. 8) of the preset, whatever family is flown later;
        # a lift of the wrong sign would make the fit's square root warn
        with np.errstate(invalid="ignore", divide="ignore"):
            a = lift_fit(replace(model, kinematics="paper", fourier=None)).a
        errors, more = hover_problems(model.preset, a)
        warnings += more
        # on a passive hinge the stroke family's flip timing no longer steers (its orbit is
        # not unique): the flown family's own trim, in the controller, says what is wrong
        if not errors and model.preset.hinge is None:
            from mfi.sim.trim import find_trim  # lazy: start-up time

            # the orbit of the lqr's default family (tens of ms)
            try:
                find_trim(replace(model, kinematics="stroke", fourier=None))
            except MfiInputError:
                errors = [no_hover_orbit(model.preset, math.sqrt(model.mass * model.g / a))]
    for w in warnings:  # the field out of range first: it usually says why hover fails
        sys.stderr.write(f"mfi: warning: {w}\n")
    if errors:
        raise MfiInputError(errors[0])
    return resolve_lift_maximum(model)


def _seed(seed: int) -> None:
    if seed < 0:
        raise MfiInputError(f"--seed must be a non-negative integer, got {seed}")


def _vec(v) -> str:
    """A vector with 3 significant digits, e.g. ``(1.23e-05, 0, -4.56e-07)``."""
    return "(" + ", ".join(f"{float(x):.3g}" for x in v) + ")"


def _linear(terms: list[tuple[float, str]]) -> str:
    """``a x + b y`` with 3 significant digits and the sign as the operator: ``a x - |b| y``."""
    out = ""
    for i, (coef, name) in enumerate(terms):
        mag = f"{abs(coef):.2e} {name}"
        if i == 0:
            out = f"-{mag}" if coef < 0 else mag
        else:
            out += f" - {mag}" if coef < 0 else f" + {mag}"
    return out



#: Set by :func:`mfi.cli.main` for a ``--json`` run: a caller that reads one JSON object gets
#: no progress display either, even on a terminal.
_NO_PROGRESS = False


class _Progress:
    """A progress bar on stderr (so that --json output on stdout stays clean); none at all in a
    ``--json`` run (:data:`_NO_PROGRESS`).

    It moves from the moment it opens: a spinner, a pulsing bar and the elapsed time while no
    count has come yet (compiling kernels, a flight, frames being set up), then the bar, the
    count and the time left once ``done/total`` arrive.  Shown only when ``enabled`` (the CLI
    passes ``sys.stderr.isatty()``); ``console`` is for tests.
    """

    def __init__(self, label: str, enabled: bool = True, console=None):

        self._p = Progress(SpinnerColumn(), TextColumn(label), BarColumn(),
                           TextColumn("{task.fields[count]}"), TimeElapsedColumn(),
                           TimeRemainingColumn(),
                           console=console or Console(stderr=True), transient=True,
                           disable=not enabled or _NO_PROGRESS)
        self._task = None

    def __enter__(self):
        self._p.__enter__()
        self._task = self._p.add_task("", total=None, count="")  # total None: pulsing
        return self

    def __exit__(self, *exc):
        return self._p.__exit__(*exc)

    def __call__(self, done: int, total: int) -> None:
        self._p.update(self._task, completed=done, total=total, count=f"{done}/{total}")


#: ``mfi.kinematics.FAMILIES.help()`` written out, since importing the registry would load numba
#: before any input is checked; tests/test_kinematics_registry.py holds the two equal
_FAMILIES_HELP = (
    "paper: paper eq. 8: flip timing alpha_r, alpha_l (pitch, yaw), rotation amplitude gamma "
    "(roll), frequency f (lift); antisymmetric: paper eq. 8 with gamma raising one wing's "
    "rotation amplitude and lowering the other's (a monotone roll map); stroke: mean stroke "
    "offset phi0 (pitch), differential stroke amplitude dPhi (roll), antisymmetric flip timing "
    "kappa (yaw), frequency f (lift); fourier: Fourier series of stroke, deviation and rotation "
    "(measured kinematics), steered as stroke: phi0 (pitch), dPhi (roll), kappa (yaw), f "
    "(lift); paper-liftmax: paper eq. 8 about the model's lift maximum: nominal rotation "
    "amplitude identified as the amplitude of largest mean lift; robot: steering by the stroke "
    "alone, as insect-scale robots: mean stroke offset phi0 (pitch), differential stroke "
    "amplitude dPhi (roll), antisymmetric second-harmonic stroke shape sigma (yaw), frequency "
    "f (lift), symmetric rotation.")
RollOpt = Annotated[str, typer.Option("--kinematics", "--roll-parameterization",
                                      help="Kinematics family (--roll-parameterization is its "
                                           "former name): " + _FAMILIES_HELP)]
KinOpt = Annotated[str | None, typer.Option(
    "--kinematics", help="Kinematics family (stroke by default for lqr; paper and "
                         "paper-monotone fly paper only, paper-stroke stroke, paper-tuned "
                         "paper-liftmax): " + _FAMILIES_HELP)]
InducedOpt = Annotated[bool, typer.Option(
    "--induced-flow", help="Add the momentum-theory downwash through the stroke plane (the "
                           "weight carried by the disc the wings sweep; docs/spec.md section "
                           "8). Off by default.")]
BodyDragOpt = Annotated[bool, typer.Option(
    "--body-drag", help="Add the drag of the body ellipsoid in the air-relative velocity "
                        "(docs/spec.md section 8). Off by default.")]


def _terms(induced_flow: bool, body_drag: bool) -> dict:
    """The keyword ``terms`` of :func:`_model` for ``--induced-flow`` and ``--body-drag``;
    empty with both off, so that the model is the default one (same key, same caches)."""
    if not (induced_flow or body_drag):
        return {}
    from mfi.model import AeroTerms  # lazy: start-up time

    return {"terms": AeroTerms(induced_flow=induced_flow, body_drag=body_drag)}


def _terms_meta(model) -> dict:
    """``{"aero_terms": {...}}`` for the JSON of a run whose model has a switch of
    docs/spec.md section 8 on; empty otherwise (the JSON of other runs unchanged)."""
    d = model.terms.key_dict()
    return {"aero_terms": d} if ("induced_flow" in d or "body_drag" in d) else {}


_EXAMPLES = {"--position-mm": "15,40,-20", "--attitude-deg": "30,-45,60",
             "--wind-mps": "0.2,0,0"}


def _numbers(text: str, option: str, n: int, example: str) -> tuple[float, ...]:
    """``n`` finite numbers separated by commas, or a one-line error naming ``option``."""
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        vals = ()
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise MfiInputError(f"{option} needs {n} finite numbers separated by commas, e.g. "
                            f"{option} {example}; got {text!r}")
    return vals


# Lists, though each is given at most once (:func:`_once`): click keeps only the last of a
# single-valued option given twice, and a second --gust would replace the first in silence.
WindOpt = Annotated[list[str] | None, typer.Option(
    "--wind-mps", help="Steady wind VX,VY,VZ [m/s] in W (z up).", metavar="VX,VY,VZ")]
GustOpt = Annotated[list[str] | None, typer.Option(
    "--gust", help="1-cosine gust AXIS,AMPLITUDE_MPS,START_S,DURATION_S (axis x, -y, z, ...); "
                   "one per flight.", metavar="AXIS,A,T0,D")]
TurbOpt = Annotated[list[str] | None, typer.Option(
    "--turbulence", help="Dryden turbulence SIGMA_MPS,LENGTH_M on every axis.",
    metavar="SIGMA,L")]
DropOpt = Annotated[list[str] | None, typer.Option(
    "--raindrop", help="A raindrop T_S,MASS_KG,VX,VY,VZ (its velocity in W); repeatable.",
    metavar="T,M,VX,VY,VZ")]
RainOpt = Annotated[list[str] | None, typer.Option(
    "--rain", help="Vertical rain RATE_PER_S,MASS_KG,SPEED_MPS (Poisson hits, seeded).",
    metavar="RATE,M,SPEED")]
DistOpt = Annotated[Path | None, typer.Option(
    "--disturbance", help="TOML file of disturbances (keys wind_mps, gust, turbulence, "
                          "raindrops, rain); the flags above override it.", metavar="FILE")]


def _once(values, option: str, example: str) -> str | None:
    """The one value of an option that a flight has one of, or a one-line error if it was
    given more than once (typer would keep the last in silence)."""
    if values is None or isinstance(values, str):
        return values
    if len(values) > 1:
        raise MfiInputError(f"{option} was given {len(values)} times; a flight has one "
                            f"{option.removeprefix('--')} (e.g. {option} {example}): give it "
                            "once")
    return values[0] if values else None


def _disturbance(seed: int, wind_mps, gust, turbulence, raindrop, rain, disturbance):
    """The :class:`~mfi.disturbances.spec.DisturbanceSpec` of the disturbance flags; its
    warnings (:meth:`~mfi.disturbances.spec.DisturbanceSpec.warnings`) go to stderr."""


    wind_mps = _once(wind_mps, "--wind-mps", _EXAMPLES["--wind-mps"])
    gust = _once(gust, "--gust", "x,1.0,0.05,0.1")
    turbulence = _once(turbulence, "--turbulence", "0.3,0.02")
    rain = _once(rain, "--rain", "100,4.2e-6,6.5")
    spec = DisturbanceSpec() if disturbance is None else DisturbanceSpec.from_toml(disturbance)
    kw: dict = {"seed": seed}
    if wind_mps is not None:
        kw["wind_mps"] = _triple(wind_mps, "--wind-mps")
    if gust is not None:
        parts = gust.split(",")
        if len(parts) != 4:
            raise MfiInputError(f"--gust needs AXIS,AMPLITUDE_MPS,START_S,DURATION_S, e.g. "
                                f"--gust x,1.0,0.05,0.1; got {gust!r}")
        kw["gust"] = (parts[0].strip(), *_numbers(",".join(parts[1:]), "--gust (numbers)", 3,
                                                   "x,1.0,0.05,0.1"))
    if turbulence is not None:
        kw["turbulence"] = _numbers(turbulence, "--turbulence", 2, "0.3,0.02")
    if raindrop:
        kw["raindrops"] = spec.raindrops + tuple(
            _numbers(d, "--raindrop", 5, "0.1,4.2e-6,0,0,-6.5") for d in raindrop)
    if rain is not None:
        kw["rain"] = _numbers(rain, "--rain", 3, "100,4.2e-6,6.5")
    spec = replace(spec, **kw)
    for w in spec.warnings():
        sys.stderr.write(f"mfi: warning: {w}\n")
    return spec


def _triple(text: str, option: str) -> tuple[float, float, float]:
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        vals = ()
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise MfiInputError(f"{option} needs three finite numbers separated by commas, e.g. "
                            f"{option} {_EXAMPLES[option]}; got {text!r}")
    if option == "--position-mm" and math.hypot(*vals) > ENVELOPE_MM:
        raise MfiInputError(f"{option} {text} is {math.hypot(*vals):.4g} mm from the origin, "
                            f"outside the flight envelope of {ENVELOPE_MM:g} mm, where a flight "
                            f"is ended as diverged before its first wingbeat; give the "
                            f"position in millimetres, e.g. {option} {_EXAMPLES[option]}")
    return vals  # type: ignore[return-value]


#: Radius of the flight envelope [mm]: :data:`mfi.sim.status.MAX_DISTANCE_M` (not imported:
#: that module loads the compiler, and option errors should come at once; a test checks that
#: they agree).
ENVELOPE_MM = 1000.0


def _check_attitude(att: tuple[float, float, float]) -> None:
    """ZYX Euler angles in their principal ranges: roll, yaw in (-180, 180], pitch [-90, 90]."""
    roll, pitch, yaw = att
    if not (-180 < roll <= 180 and -90 <= pitch <= 90 and -180 < yaw <= 180):
        raise MfiInputError(f"--attitude-deg {roll:g},{pitch:g},{yaw:g} is out of range: roll "
                            "and yaw must lie in (-180, 180] deg (write -180 as 180) and pitch in "
                            "[-90, 90] deg; e.g. --attitude-deg 30,-45,60")


# made from the registries, which load no sensor model (numba) until a suite is built
SensorsOpt = Annotated[str, typer.Option(
    "--sensors", help="Sensor suite: a suite file FILE.toml (an example: "
                      "mfi/sensing/suite_files/example.toml) or a name, "
                      + SUITES.help(default="ideal"),
    metavar="NAME|FILE.toml")]
EstimatorOpt = Annotated[str | None, typer.Option(
    "--estimator", help="State estimator the controller flies on (default: the suite's own): "
                        + ESTIMATORS.help(), metavar="NAME")]


ControllerOpt = Annotated[str | None, typer.Option(
    help="Controller: " + CONTROLLER_BUILDERS.help(default=DEFAULT_CONTROLLER))]


def _controller(controller: str | None, suite) -> str:
    """``--controller``, or the default for the suite when none is named."""
    from mfi.sensing.metrics import default_controller  # lazy: start-up time

    return controller if controller is not None else default_controller(suite.sensors)


def _suite(sensors: str, estimator: str | None):
    """The suite of ``--sensors``, checked with ``--estimator`` before anything runs."""

    suite = get_suite(sensors)
    name = suite.default_estimator() if estimator is None else estimator
    if name not in ESTIMATORS:
        raise MfiInputError(f"unknown estimator {name!r}; use one of {sorted(ESTIMATORS)}")
    return suite


def _sensing_lines(rep: dict | None) -> list[str]:
    """Text lines of a sensing report: suite, estimator, criterion, estimation error, drift."""
    if not rep:
        return []
    out = [f"sensors {rep['suite']}, estimator {rep['estimator']}, recovery criterion "
           f"{rep['recovery_criterion']}"]
    err = rep.get("estimation_error")
    if err and err["position_mm"]["rms"] is not None:
        units = {"mm": "mm", "mps": "m/s", "deg": "deg", "radps": "rad/s"}
        out.append("estimation error RMS (worst): " + ", ".join(
            f"{k.rsplit('_', 1)[0]} {v['rms']:.3g} ({v['worst']:.3g}) "
            f"{units[k.rsplit('_', 1)[1]]}" for k, v in err.items()))
    d = rep.get("drift")
    if d:
        def f(v, p):
            return "n/a" if v is None else f"{v:.{p}f}"

        out.append(f"drift: final speed {f(d['final_speed_mmps'], 2)} mm/s, over the last 20 "
                   f"wingbeats {f(d['drift_mmps'], 2)} mm/s, horizontal "
                   f"{f(d['final_horizontal_mm'], 1)} mm from the target, altitude error "
                   f"{f(d['final_altitude_mm'], 1)} mm")
    return out


FormatOpt = Annotated[str, typer.Option(
    "--format", help="Table format: csv (default) or netcdf (xarray-ready, needs mfi[netcdf]).",
    metavar="csv|netcdf")]


def _check_format(fmt: str) -> None:
    """``--format`` of hover and montecarlo, checked before anything runs."""
    if fmt not in ("csv", "netcdf"):
        raise MfiInputError(f"--format must be csv or netcdf, got {fmt!r}")
    if fmt == "netcdf":
        from mfi.dataset import require_netcdf  # lazy: start-up time

        require_netcdf()




def _check_flight_work(wingbeats: int, suite, estimator: str | None, model, dist=None,
                       flights: int = 1, held: int | None = None,
                       options: str | None = None, resumable: bool = False) -> float:
    """The work limits (:mod:`mfi.limits`) of ``flights`` flights of ``wingbeats`` under
    ``suite`` and the disturbance ``dist``, before anything is allocated; returns the estimated
    duration [s].  ``options`` names the inputs in the message (default ``--wingbeats N``)."""

    check_count("--wingbeats", wingbeats)
    name = estimator or suite.default_estimator()
    python = not (suite.ideal and name == "full-state")
    rates = [float(getattr(s, "rate_hz", 0.0)) for s in suite.sensors] if python else []
    # a gust or turbulence is sampled for the whole flight; a steady wind is one row
    timed = dist is not None and (dist.gust is not None or dist.turbulence is not None)
    return check_flights(wingbeats, flights, held=held, python=python, sample_rates_hz=rates,
                         wind_steps=model.numerics.steps_per_wingbeat if timed else 0,
                         options=options, resumable=resumable,
                         compiled_sensing=python and _compiled_sensing(suite, name))


def _compiled_sensing(suite, estimator: str) -> bool:
    """Whether the flights of ``suite`` under ``estimator`` fly the compiled sensed loop (the
    EKF, every sensor with a compiled form; ``docs/sensing.md``), for the time estimate."""
    from mfi.sensing.compiled import pack_sensor  # lazy: start-up time (numba)

    return estimator == "ekf" and all(pack_sensor(s) is not None for s in suite.sensors)


def _check_batch_work(n: int, chunk: int, wingbeats: int, suite, estimator: str | None, model,
                      dist=None, runs: int = 1, resumable: bool = False) -> float:
    """The work limits of ``runs`` Monte Carlo runs of ``n`` flights, ``chunk`` of them in
    memory at once (``--n``, ``--chunk``, ``--wingbeats``); returns the estimated duration.
    ``resumable``: one ``mfi montecarlo`` run, whose length is only warned about."""

    check_count("--n", n)
    check_count("--chunk", chunk)
    return _check_flight_work(wingbeats, suite, estimator, model, dist, flights=n * runs,
                              held=min(chunk, n),
                              options=f"--n {n} and --wingbeats {wingbeats}",
                              resumable=resumable)


def _check_basin_work(n: int, wingbeats: int, model) -> float:
    """The work limits of ``mfi basin``: two Monte Carlo runs (at rest, moving) of ``n``
    flights per controller of :func:`mfi.experiments.basin.default_runs`, in default chunks."""

    return _check_batch_work(n, MonteCarloSpec.chunk, wingbeats, get_suite("ideal"), None, model,
                             runs=2 * len(default_runs()))
