"""The options of a Monte Carlo run: :class:`MonteCarloSpec`, one object described once.

Each field carries, as metadata (:func:`mfi.options.option`), its unit, its help text, the
default ``mfi montecarlo`` shows and its limits.  A spec checks its values against those limits
(:func:`mfi.options.check_fields`: a one-line error naming the flag), the run stores it in
``run.json`` (:mod:`mfi.experiments.montecarlo_store`) and the CLI builds the command's options
from it (:func:`mfi.cli.options.dataclass_parameters`), so an option is written in one place.
:class:`RunOptions` are the options of how a run runs (not stored: the results do not depend on
them).  How a flight draws its start from the spec is
:func:`mfi.experiments.montecarlo_flights.draw_flight`.

This module imports nothing heavy (no numpy, no kernels), so that the CLI can read the fields
when it starts.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from mfi.errors import MfiInputError
from mfi.options import at_least_one, check_fields, one_of, option, seed_value, up_to

__all__ = ["MonteCarloSpec", "RunOptions", "ATTITUDE_SAMPLINGS", "FORMATS"]

#: Ways to draw the initial attitude (:func:`mfi.experiments.montecarlo_flights.draw_flight`).
ATTITUDE_SAMPLINGS = ("euler", "uniform")

#: The formats of the table of all flights (``--format``).
FORMATS = ("csv", "netcdf")

_CHUNK_HELP = ("Flights per chunk (unit of distribution with --scheduler; each is stored in "
               "parts of about a second of work, kept on Ctrl-C).")


@dataclass(frozen=True)
class MonteCarloSpec:
    """Everything a Monte Carlo run depends on (stored as ``run.json``).

    Each field's unit, help text, command-line default and limits are its metadata
    (:func:`mfi.options.option`); a bad value raises :class:`~mfi.errors.MfiInputError`
    naming the flag.
    """

    n: int = option(help="Number of flights.", unit="1", check=at_least_one, cli_default=1000)
    seed: int = option(help="Seed of the random draws and of the sensor noise.", unit="1",
                       check=seed_value, cli_default=0, order=1)
    max_position_mm: float = option(40.0, help="Each initial position component in +-this.",
                                    unit="mm", order=3,
                                    check=up_to(1000.0, "the flight envelope is 1 m"))
    max_attitude_deg: float = option(60.0, help="Each initial Euler angle in +-this.",
                                     unit="deg", order=3,
                                     check=up_to(180.0, "Euler angles repeat beyond 180 deg"))
    mass_error_pct: float = option(0.0, help="Flight mass off by up to +-this percent.",
                                   unit="%", order=3,
                                   check=up_to(100.0, "the mass must stay positive", True))
    inertia_error_pct: float = option(
        0.0, help="Each principal inertia off by up to +-this percent.", unit="%", order=3,
        check=up_to(100.0, "the inertia must stay positive", True))
    wingbeats: int = option(200, help="Wingbeats per flight.", unit="wingbeats",
                            check=at_least_one)
    #: None: :func:`mfi.sensing.metrics.default_controller` of the suite, resolved and stored
    #: at construction (``lqr``, or ``lqr-velocity`` without absolute position).
    controller: str | None = option(None, help="Controller name (mfi.controllers).")
    preset: str = option("mfi", help="Preset name or path to a TOML file.")
    chunk: int = option(250, help=_CHUNK_HELP, unit="flights", check=at_least_one)
    kinematics: str | None = option(None, help="Kinematics family (None: the controller's).")
    attitude_sampling: str = option(
        "euler", help="euler (each angle in +-max-attitude-deg) or uniform (uniform random "
        "rotations).", check=one_of(ATTITUDE_SAMPLINGS), order=2)
    max_speed_mps: float = option(0.0, help="Each initial velocity component in +-this.",
                                  unit="m/s", order=3,
                                  check=up_to(10.0, "the flight envelope is 10 m/s"))
    max_rate_radps: float = option(0.0, help="Each initial body rate in +-this.",
                                   unit="rad/s", order=3,
                                   check=up_to(1e4, "faster than any flyer spins"))
    #: :meth:`mfi.disturbances.spec.DisturbanceSpec.to_json` of the disturbance, or None.
    disturbance: dict | None = option(None, cli=False, help="The disturbance (the JSON of "
                                      "mfi.disturbances.spec.DisturbanceSpec), or None.")
    #: None: the suite's own estimator, resolved and stored at construction.
    sensors: str = option("ideal", help="Sensor suite (mfi.sensing.suites): a name or a file.")
    estimator: str | None = option(None, help="Estimator the controller flies on.")

    def __post_init__(self) -> None:
        check_fields(self)
        if self.disturbance is not None:
            object.__setattr__(self, "disturbance", self.disturbance_spec().to_json())
        if self.estimator is None or self.controller is None:
            from mfi.sensing.metrics import default_controller  # lazy: start-up time
            from mfi.sensing.suites import get_suite  # lazy: start-up time

            suite = get_suite(self.sensors)
            if self.estimator is None:
                object.__setattr__(self, "estimator", suite.default_estimator())
            if self.controller is None:
                object.__setattr__(self, "controller", default_controller(suite.sensors))

    @property
    def sensed(self) -> bool:
        """Whether the flights fly on an estimate (a suite other than ideal's true state)."""
        return not (self.sensors == "ideal" and self.estimator == "full-state")

    def disturbance_spec(self):
        """The :class:`~mfi.disturbances.spec.DisturbanceSpec` of the run (seeded by ``seed``)."""
        from mfi.disturbances.spec import DisturbanceSpec  # lazy: start-up time

        if self.disturbance is None:
            return DisturbanceSpec(seed=self.seed)
        return DisturbanceSpec.from_json({**self.disturbance, "seed": self.seed})

    @property
    def n_chunks(self) -> int:
        """Chunks of :attr:`chunk` flights (the last one may be shorter)."""
        return -(-self.n // self.chunk)

    def chunk_range(self, c: int) -> range:
        """The flights of chunk ``c``."""
        return range(c * self.chunk, min(self.n, (c + 1) * self.chunk))


_ADDRESS = re.compile(r"^([a-z]+://\S+|[\w.\-]+:\d+)$")


def _out_dir(flag: str, value) -> None:
    if str(value) == "":
        raise MfiInputError("the output directory must not be empty; pass --out DIR")


def _scheduler(flag: str, value) -> None:
    if value and not _ADDRESS.match(value):
        raise MfiInputError(f"{flag} must be a Dask scheduler address such as "
                            f"tcp://127.0.0.1:8786, got {value!r}")


def _workers(flag: str, value) -> None:
    if not (isinstance(value, int) and value >= 0):
        raise MfiInputError(f"{flag} must be an integer >= 0 (0: one per core), got {value!r}")


def _format(flag: str, value) -> None:
    if value not in FORMATS:
        raise MfiInputError(f"{flag} must be one of {', '.join(FORMATS)}, got {value!r}")


_WORKERS_HELP = ("Local processes for a run with sensors, whose flights fly one at a time (0: "
                 "one per core, at least 4 flights each; the results do not depend on it).")


@dataclass(frozen=True)
class RunOptions:
    """How a Monte Carlo run runs: where, in what format, on what; the flights and the files do
    not depend on it, so it is not stored (:func:`mfi.experiments.montecarlo.run_montecarlo`)."""

    out: Path = option(Path("mfi-out/montecarlo"), help="Output directory.", check=_out_dir)
    fmt: str = option("csv", flag="--format", check=_format, order=3,
                      help="Table format: csv (flights.csv) or netcdf (montecarlo.nc).")
    resume: bool = option(False, help="Continue the run in --out (its parts are checked; a "
                          "damaged one is flown again).")
    scheduler: str | None = option(None, help="Dask scheduler address (tcp://host:port).",
                                   check=_scheduler, order=1)
    workers: int = option(0, help=_WORKERS_HELP, unit="processes", check=_workers, order=2)

    def __post_init__(self) -> None:
        check_fields(self)
