"""Studies: ``wind``, ``results``, ``mintime``, ``basin``, ``agility``."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from mfi.cli.common import (
    JsonOpt,
    OutOpt,
    PresetOpt,
    _check_basin_work,
    _check_flight_work,
    _emit,
    _model,
    _seed,
    app,
)
from mfi.errors import MfiInputError
from mfi.experiments.basin import BasinConfig, basin_table, run_basin
from mfi.limits import check_count, check_flights
from mfi.sensing.suites import get_suite


def _family(name: str) -> str:
    """The registered name of the family ``name`` (a one-line error for an unknown one)."""
    from mfi.kinematics import family  # lazy: start-up time

    return family(name).name


@app.command()
def wind(preset: PresetOpt = "mfi",
         flights: Annotated[int, typer.Option(help="Turbulence flights per sigma.")] = 100,
         seed: Annotated[int, typer.Option(help="Seed of the turbulence realisations "
                                           "(flight i: (seed, i)).")] = 0,
         wingbeats: Annotated[int, typer.Option(help="Wingbeats per flight.")] = 300,
         kinematics: Annotated[str | None, typer.Option(
             "--kinematics", help="Fly the LQR on this family alone (default: on stroke and "
             "on antisymmetric); e.g. robot for a preset with a passive hinge.")] = None,
         out: OutOpt = Path("mfi-out/wind"),
         as_json: JsonOpt = False) -> None:
    """Wind study of the LQR configurations: steady wind held per direction, 1-cosine gusts,
    Dryden turbulence, a raindrop (tables, JSON, figure)."""
    from mfi.experiments.wind import (  # lazy: start-up time
        WindStudyConfig,
        run_wind_study,
        study_size,
        tables,
        write_wind_study,
    )

    _seed(seed)
    check_count("--flights", flights)
    check_count("--wingbeats", wingbeats)
    model = _model(preset)  # validate the preset before anything runs
    cfg = WindStudyConfig(flights=flights, seed=seed, wingbeats=wingbeats, preset=preset,
                          **({} if kinematics is None else
                             {"configurations": (("lqr", _family(kinematics)),)}))
    total, held = study_size(cfg)
    # the gusts and the turbulence are sampled for whole flights
    check_flights(wingbeats, total, held=held, wind_steps=model.numerics.steps_per_wingbeat,
                  options=f"--flights {flights} and --wingbeats {wingbeats}")

    def note(msg: str) -> None:
        if sys.stderr.isatty():
            sys.stderr.write(f"mfi: {msg}\n")

    study = run_wind_study(cfg, progress=note)
    files = write_wind_study(study, out)
    _emit(study | {"files": files}, as_json,
          [tables(study), f"wrote {', '.join(files.values())}"])


@app.command()
def results(preset: PresetOpt = "mfi",
            out: OutOpt = Path("mfi-out/results"),
            wingbeats: Annotated[int, typer.Option(help="Wingbeats per flight.")] = 200,
            as_json: JsonOpt = False) -> None:
    """The paper's scenario under every controller that returns to the target (all but
    lqr-velocity, and lqr-attitude, which mfi agility studies): figures and a comparison
    table."""
    from mfi.experiments.results import RUNS, compare_controllers  # lazy: start-up time

    check_count("--wingbeats", wingbeats)
    model = _model(preset)
    _check_flight_work(wingbeats, get_suite("ideal"), None, model, flights=len(RUNS),
                       held=1)  # one flight per row of the table, one at a time
    res = compare_controllers(model, out, wingbeats)
    _emit(res, as_json, [Path(res["table"]).read_text(), f"wrote {out}"])


@app.command()
def mintime(preset: PresetOpt = "mfi",
            kinematics: Annotated[str, typer.Option(
                "--kinematics", help="Families to optimise, comma-separated (default stroke); "
                "the authority bound is given for every family a controller flies.")] = "stroke",
            max_nfev: Annotated[int, typer.Option(
                "--max-nfev", help="Solver evaluations per horizon.")] = 200,
            out: OutOpt = Path("mfi-out/mintime"),
            as_json: JsonOpt = False) -> None:
    """Fastest recovery of the paper's scenario under the parameter limits (trajectory
    optimisation, authority bound) and each controller against it (minutes)."""
    from mfi.experiments.mintime import (  # lazy: start-up time
        run_mintime,
        table_lines,
        write_mintime,
    )
    from mfi.kinematics import family  # lazy: start-up time

    fams = tuple(family(k.strip()).name for k in kinematics.split(",") if k.strip())
    if not fams or max_nfev < 1:
        raise MfiInputError("--kinematics needs at least one family and --max-nfev must be at "
                            "least 1")
    model = _model(preset)

    def note(entry: dict) -> None:
        if sys.stderr.isatty():
            sys.stderr.write(f"mfi: horizon {entry['n']}: "
                             f"{'feasible' if entry['feasible'] else 'not found'}\n")

    res = run_mintime(model, fams, progress=note, max_nfev=max_nfev)
    files = write_mintime(res, out)
    _emit({k: v for k, v in res.items()} | {"files": files}, as_json,
          [*table_lines(res), f"wrote {', '.join(files.values())}"])


@app.command()
def basin(preset: PresetOpt = "mfi",
          n: Annotated[int, typer.Option("--n", help="Flights per run.")] = 250,
          seed: Annotated[int, typer.Option(help="Seed of the random starts.")] = 11,
          max_speed_mps: Annotated[float, typer.Option(
              "--max-speed-mps", help="Moving starts: each velocity component in +-this.")] = 0.3,
          max_rate_radps: Annotated[float, typer.Option(
              "--max-rate-radps", help="Spinning starts: each body rate in +-this.")] = 20.0,
          wingbeats: Annotated[int, typer.Option(help="Wingbeats per flight.")] = 200,
          kinematics: Annotated[str | None, typer.Option(
              "--kinematics", help="Fly the LQR on this family alone (default: the recovery "
              "studies' rows); e.g. robot for a preset with a passive hinge.")] = None,
          out: OutOpt = Path("mfi-out/basin"),
          as_json: JsonOpt = False) -> None:
    """Success rate against the angle from upright for every controller (but paper,
    paper-monotone, lqr-velocity and lqr-attitude), uniform random attitudes, at rest and
    moving and spinning (Monte Carlo runs; minutes)."""

    _seed(seed)
    _check_basin_work(n, wingbeats, _model(preset))  # the preset, and mfi.limits
    cfg = BasinConfig(n=n, seed=seed, max_speed_mps=max_speed_mps,
                      max_rate_radps=max_rate_radps, wingbeats=wingbeats, preset=preset)

    def note(msg: str) -> None:
        if sys.stderr.isatty():
            sys.stderr.write(f"mfi: {msg}\n")

    fam = None if kinematics is None else _family(kinematics)
    res = run_basin(cfg, out, runs=None if fam is None else [("lqr", fam, f"lqr-{fam}")],
                    progress=note)
    _emit(res, as_json, [*basin_table(res), f"wrote {', '.join(res['files'].values())}"])


@app.command()
def agility(preset: PresetOpt = "mfi",
            kinematics: Annotated[str, typer.Option(
                "--kinematics", help="Kinematics family the controllers fly (default stroke); "
                "a controller designed for another family only is skipped, and said so.")
            ] = "stroke",
            controllers: Annotated[str | None, typer.Option(
                "--controllers", help="Controllers to fly, comma-separated (default: every "
                "registered one that flies the family).")] = None,
            perturbations: Annotated[str | None, typer.Option(
                "--perturbations", help="Perturbations, comma-separated (default all): "
                "roll+100, pitch+40, pitch-40, pitch+160, yaw+45.")] = None,
            kinds: Annotated[str, typer.Option(
                "--kinds", help="offset (a start rotated from level, at rest), impulse (an "
                "angular impulse at t = 0 from level), or both, comma-separated.")
            ] = "offset,impulse",
            wingbeats: Annotated[int, typer.Option(help="Wingbeats per flight.")] = 100,
            out: OutOpt = Path("mfi-out/agility"),
            as_json: JsonOpt = False) -> None:
    """Attitude agility from hover as the fruit-fly experiments measure it: roll, pitch and
    yaw perturbations (offsets and impulsive kicks), the correction time of every controller
    in wingbeats and ms next to the fly's (table, CSV, JSON, figure; docs/agility.md)."""
    from mfi.experiments.agility import (  # lazy: start-up time
        agility_study,
        agility_table,
        select_controllers,
        select_perturbations,
    )
    from mfi.kinematics import family  # lazy: start-up time

    check_count("--wingbeats", wingbeats)
    perts = select_perturbations(perturbations, kinds)
    names = select_controllers(controllers)
    fam = family(kinematics).name
    model = _model(preset)
    _check_flight_work(wingbeats, get_suite("ideal"), None, model,
                       flights=len(perts) * len(names), held=1)

    def note(msg: str) -> None:
        if sys.stderr.isatty():
            sys.stderr.write(f"mfi: {msg}\n")

    res = agility_study(model, out, kinematics=fam, controllers=",".join(names),
                        perturbations=perts, wingbeats=wingbeats, progress=note)
    files = res["files"]
    body = {k: v for k, v in res.items() if k != "traces"}
    skipped = [f"skipped {s['controller']}: {s['reason']}" for s in res["skipped"]]
    _emit(body | {"files": files}, as_json,
          [*agility_table(res), *skipped, f"wrote {', '.join(files.values())}"])
