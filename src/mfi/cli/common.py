"""What every command shares: the Typer app, the option types, the parsers of option values."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Annotated

import typer

from mfi.errors import MfiInputError

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  rich_markup_mode=None,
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


def _model(preset: str, **kw):
    from mfi.model import default_model
    from mfi.morphology import plausibility_warnings

    model = default_model(preset, **kw)
    for w in plausibility_warnings(model.preset):
        sys.stderr.write(f"mfi: warning: {w}\n")
    return model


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



class _Progress:
    """A rich progress bar on stderr (so that --json output on stdout stays clean)."""

    def __init__(self, label: str, enabled: bool = True):
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

        self._p = Progress(TextColumn(label), BarColumn(), TextColumn("{task.completed}/"
                           "{task.total}"), TimeRemainingColumn(),
                           console=Console(stderr=True), transient=True, disable=not enabled)
        self._task = None

    def __enter__(self):
        self._p.__enter__()
        return self

    def __exit__(self, *exc):
        return self._p.__exit__(*exc)

    def __call__(self, done: int, total: int) -> None:
        if self._task is None:
            self._task = self._p.add_task("", total=total)
        self._p.update(self._task, completed=done, total=total)


RollOpt = Annotated[str, typer.Option("--kinematics", "--roll-parameterization",
                                      help="Kinematics family: paper, antisymmetric, stroke, "
                                           "fourier or paper-liftmax (--roll-parameterization "
                                           "is its former name).")]
KinOpt = Annotated[str | None, typer.Option(
    "--kinematics", help="Kinematics family: stroke (the default for lqr), antisymmetric, "
                         "paper, fourier or paper-liftmax (paper and paper-monotone fly paper "
                         "only, paper-stroke stroke, paper-tuned paper-liftmax).")]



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


WindOpt = Annotated[str | None, typer.Option(
    "--wind-mps", help="Steady wind VX,VY,VZ [m/s] in W (z up).", metavar="VX,VY,VZ")]
GustOpt = Annotated[str | None, typer.Option(
    "--gust", help="1-cosine gust AXIS,AMPLITUDE_MPS,START_S,DURATION_S (axis x, -y, z, ...).",
    metavar="AXIS,A,T0,D")]
TurbOpt = Annotated[str | None, typer.Option(
    "--turbulence", help="Dryden turbulence SIGMA_MPS,LENGTH_M on every axis.",
    metavar="SIGMA,L")]
DropOpt = Annotated[list[str] | None, typer.Option(
    "--raindrop", help="A raindrop T_S,MASS_KG,VX,VY,VZ (its velocity in W); repeatable.",
    metavar="T,M,VX,VY,VZ")]
RainOpt = Annotated[str | None, typer.Option(
    "--rain", help="Vertical rain RATE_PER_S,MASS_KG,SPEED_MPS (Poisson hits, seeded).",
    metavar="RATE,M,SPEED")]
DistOpt = Annotated[Path | None, typer.Option(
    "--disturbance", help="TOML file of disturbances (keys wind_mps, gust, turbulence, "
                          "raindrops, rain); the flags above override it.", metavar="FILE")]


def _disturbance(seed: int, wind_mps, gust, turbulence, raindrop, rain, disturbance):
    """The :class:`~mfi.disturbances.spec.DisturbanceSpec` of the disturbance flags."""
    from dataclasses import replace

    from mfi.disturbances.spec import DisturbanceSpec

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
    return replace(spec, **kw)


def _triple(text: str, option: str) -> tuple[float, float, float]:
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        vals = ()
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise MfiInputError(f"{option} needs three finite numbers separated by commas, e.g. "
                            f"{option} {_EXAMPLES[option]}; got {text!r}")
    return vals  # type: ignore[return-value]


def _check_attitude(att: tuple[float, float, float]) -> None:
    """ZYX Euler angles in their principal ranges: roll, yaw in (-180, 180], pitch [-90, 90]."""
    roll, pitch, yaw = att
    if not (-180 < roll <= 180 and -90 <= pitch <= 90 and -180 < yaw <= 180):
        raise MfiInputError(f"--attitude-deg {roll:g},{pitch:g},{yaw:g} is out of range: roll "
                            "and yaw must lie in (-180, 180] deg (write -180 as 180) and pitch in "
                            "[-90, 90] deg; e.g. --attitude-deg 30,-45,60")


SensorsOpt = Annotated[str, typer.Option(
    "--sensors", help="Sensor suite: ideal (the true state, default), mocap (motion capture and "
                      "gyro), onboard (halteres, ocelli, compass, optic flow, ToF altitude), or "
                      "a suite file FILE.toml.", metavar="NAME|FILE.toml")]
EstimatorOpt = Annotated[str | None, typer.Option(
    "--estimator", help="State estimator the controller flies on (default: the suite's own; "
                        "full-state, mocap-gyro, and those of mfi.sensing.estimators).",
    metavar="NAME")]


ControllerOpt = Annotated[str | None, typer.Option(
    help="Controller: lqr (the default), lqr-velocity (no horizontal position feedback: the "
         "default for a suite without absolute position, such as onboard), paper, "
         "paper-monotone, paper-stroke, paper-tuned, large-basin.")]


def _controller(controller: str | None, suite) -> str:
    """``--controller``, or the default for the suite when none is named."""
    from mfi.control.registry import default_controller

    return controller if controller is not None else default_controller(suite.sensors)


def _suite(sensors: str, estimator: str | None):
    """The suite of ``--sensors``, checked with ``--estimator`` before anything runs."""
    from mfi.sensing.estimators import ESTIMATORS
    from mfi.sensing.suites import get_suite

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
        from mfi.dataset import require_netcdf

        require_netcdf()


