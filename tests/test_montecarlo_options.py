"""The Monte Carlo options are one object, the CLI is built from it, and every output column has
one schema that the writers and the readers share (issue 21)."""

import csv
import dataclasses
import json
import math
import typing

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from cli_run import run
from mfi import schema
from mfi.body import hover_state
from mfi.cli import app
from mfi.cli.flight import _MC_SHARED
from mfi.cli.options import dataclass_parameters, field_values, with_parameters
from mfi.dataset import flight_dataset, open_dataset
from mfi.errors import MfiInputError
from mfi.experiments import montecarlo as mc
from mfi.experiments.montecarlo import MonteCarloSpec, RunOptions
from mfi.options import check_fields, option, up_to
from mfi.sim import simulate


def _command_options(name: str) -> dict:
    """The click options of ``mfi NAME``, by parameter name."""
    command = typer.main.get_command(app).commands[name]
    return {p.name: p for p in command.params}


def _own_fields(cls):
    """The fields of ``cls`` that are an option of their own, not one shared with hover."""
    return [f for f in dataclasses.fields(cls) if f.metadata["cli"] and f.name not in _MC_SHARED]


@pytest.mark.parametrize("cls", [MonteCarloSpec, RunOptions])
def test_every_field_is_described_and_the_cli_option_is_built_from_it(cls):
    params = _command_options("montecarlo")
    for f in dataclasses.fields(cls):
        assert f.metadata["help"].strip() and "unit" in f.metadata, f.name
        if f.metadata["cli"]:
            p = params[f.name]  # every option of the object is an option of the command
            assert p.default == f.metadata["cli_default"], f.name
            if f.default is not dataclasses.MISSING:
                assert f.metadata["cli_default"] == f.default, f.name
    for f in _own_fields(cls):
        p = params[f.name]
        assert p.help == f.metadata["help"], f.name
        assert p.opts == [f.metadata["flag"] or "--" + f.name.replace("_", "-")], f.name
    # the disturbance is built from hover's flags, not an option of its own
    assert "disturbance" in params and params["disturbance"].opts == ["--disturbance"]


def test_the_command_has_exactly_the_options_of_the_objects_and_the_shared_flags():
    fields = {f.name for cls in (MonteCarloSpec, RunOptions) for f in dataclasses.fields(cls)}
    flags = set(_command_options("montecarlo")) - {"help"}
    disturbance = {"wind_mps", "gust", "turbulence", "raindrop", "rain", "disturbance"}
    assert flags == fields | disturbance | {"as_json"}
    assert len(flags) == 28  # as many as the hand-written function had


@pytest.mark.parametrize("name", [f.name for f in dataclasses.fields(MonteCarloSpec)
                                  if getattr(f.metadata["check"], "top", None) is not None])
def test_each_number_is_refused_just_past_its_limit_and_taken_at_it(name):
    f = next(f for f in dataclasses.fields(MonteCarloSpec) if f.name == name)
    top, strict = f.metadata["check"].top, f.metadata["check"].strict
    flag = "--" + name.replace("_", "-")
    base = {"n": 1, "seed": 0}
    ok = math.nextafter(top, 0.0) if strict else top
    assert getattr(MonteCarloSpec(**base, **{name: ok}), name) == ok
    for bad in (math.nextafter(top, math.inf) if not strict else top, -1.0, math.inf, math.nan):
        with pytest.raises(MfiInputError, match=flag):
            MonteCarloSpec(**base, **{name: bad})


def test_run_options_are_checked_with_the_messages_of_before():
    for kw, match in (({"out": ""}, "the output directory must not be empty"),
                      ({"scheduler": "nohost"}, "--scheduler must be a Dask scheduler address"),
                      ({"workers": -1}, r"--workers must be an integer >= 0 \(0: one per core\)"),
                      ({"fmt": "xlsx"}, "--format must be one of csv, netcdf, got 'xlsx'")):
        with pytest.raises(MfiInputError, match=match):
            RunOptions(**kw)
    assert RunOptions(scheduler="tcp://127.0.0.1:8786", workers=3).workers == 3


def test_run_json_keys_stay_those_a_resume_of_an_older_run_compares():
    """run.json of a run without disturbance or sensors has the keys it always had (so that
    --resume of a folder written by earlier versions compares the same entries)."""
    keys = ["n", "seed", "max_position_mm", "max_attitude_deg", "mass_error_pct",
            "inertia_error_pct", "wingbeats", "controller", "preset", "chunk", "kinematics",
            "attitude_sampling", "max_speed_mps", "max_rate_radps", "model_key",
            "preset_parameters", "code"]
    assert list(mc._manifest(MonteCarloSpec(n=3, seed=1))) == keys
    sensed = mc._manifest(MonteCarloSpec(n=3, seed=1, sensors="mocap"))
    assert {"sensors", "estimator", "sensor_values"} <= set(sensed)


def test_a_new_option_is_one_field():
    """An options dataclass with a field made by ``option`` is a command with that option:
    its flag, help, default and limits, and its value reaches the object."""

    @dataclasses.dataclass(frozen=True)
    class Toy:
        count: int = option(3, help="How many.", unit="1")
        speed_mps: float = option(1.0, help="How fast.", unit="m/s",
                                  check=up_to(5.0, "too fast"))

        def __post_init__(self):
            check_fields(self)

    got = []

    def toy(**opts):
        """A toy command."""
        got.append(Toy(**field_values(Toy, opts)))

    cmd = typer.Typer()
    cmd.command()(with_parameters(toy, dataclass_parameters(Toy).values()))
    cmd.command("other")(lambda: None)  # two commands: typer then wants the command's name
    result = CliRunner().invoke(cmd, ["toy", "--speed-mps", "2.5"])
    assert result.exit_code == 0, result.output
    assert got == [Toy(count=3, speed_mps=2.5)]
    helptext = CliRunner().invoke(cmd, ["toy", "--help"]).output
    assert "--count" in helptext and "How fast." in helptext
    with pytest.raises(MfiInputError, match="--speed-mps must be at most 5"):
        Toy(speed_mps=6.0)
    assert typing.get_type_hints(Toy)["speed_mps"] is float


def test_the_schemas_name_every_column_once():
    for columns in (schema.CSV_COLUMNS, schema.MONTECARLO_COLUMNS):
        assert len(set(columns)) == len(columns)
    assert schema.CSV_COLUMNS[2:2 + len(schema.STATE_COLUMNS)] == \
        schema.names(schema.STATE_COLUMNS)
    assert schema.EST_COLUMNS == tuple("est_" + n for n in schema.names(schema.STATE_COLUMNS))
    assert mc.COLUMNS == schema.MONTECARLO_COLUMNS == schema.names(schema.MONTECARLO_SCHEMA)
    assert {c.dtype for c in schema.MONTECARLO_SCHEMA} <= {"int64", "int8", "float", "text"}


def test_the_monte_carlo_writers_and_readers_share_the_schema(capsys, tmp_path):
    """flights.csv has the schema's columns; montecarlo.nc (the same run) has each column with
    the schema's units, long name and dtype, and the same values."""
    args = ["montecarlo", "--n", "3", "--wingbeats", "3", "--mass-error-pct", "5"]
    assert run(capsys, *args, "--out", str(tmp_path / "c"))[0] == 0
    assert run(capsys, *args, "--format", "netcdf", "--out", str(tmp_path / "n"))[0] == 0
    with open(tmp_path / "c" / "flights.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == list(schema.MONTECARLO_COLUMNS)
    ds = open_dataset(tmp_path / "n" / "montecarlo.nc")
    kinds = {"int64": "i", "int8": "i", "float": "f", "text": "OU"}  # text reads back as str
    for c in schema.MONTECARLO_SCHEMA:
        v = ds[c.name]
        assert (v.attrs["units"], v.attrs["long_name"]) == (c.units, c.long_name), c.name
        assert v.dtype.kind in kinds[c.dtype] and (c.dtype != "int8" or v.dtype == np.int8)
        cells = [r[c.name] for r in rows]
        if c.dtype == "text":
            assert list(v.values) == cells
        else:
            want = [float(x) if x != "" else math.nan for x in cells]
            np.testing.assert_array_equal(v.values.astype(float), want)
    summary = json.loads((tmp_path / "n" / "summary.json").read_text())
    assert summary["failures_total"] == sum(r["recovered"] != "1" for r in rows)


def test_a_flight_dataset_takes_its_units_from_the_schema(model):
    rec = simulate(model, hover_state(), schedule=np.array([[0.0, 0.0, 0.0, 130.0]]))
    ds = flight_dataset(rec, kinematics="paper", wind_w=np.zeros((len(rec.states), 3)))
    for c in (schema.TIME_COLUMN, *schema.STATE_COLUMNS, *schema.EULER_COLUMNS,
              *schema.WIND_COLUMNS, *schema.WRENCH_COLUMNS):
        assert ds[c.name].attrs["units"] == c.units, c.name
        assert ds[c.name].attrs["long_name"].startswith(c.long_name), c.name
    assert ds["wingbeat"].attrs["long_name"] == schema.WINGBEAT_COLUMN.long_name
