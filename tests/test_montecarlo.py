"""Monte Carlo: batch kernels against the reference, reproducibility, resume, Dask backend."""

import json
import signal
import subprocess
import sys
import time
from dataclasses import replace

import numba
import numpy as np
import pytest

from cli_run import run
from mfi import io as mio
from mfi.aero.reference import wingbeat_reference
from mfi.controllers import build_controller
from mfi.experiments import montecarlo as mc
from mfi.experiments.montecarlo import MonteCarloSpec, draw_flight, run_montecarlo
from mfi.model import Numerics
from mfi.sim import simulate, simulate_batch

SPEC = dict(n=12, seed=3, wingbeats=40, max_position_mm=20.0, max_attitude_deg=30.0,
            mass_error_pct=5.0, inertia_error_pct=10.0)


@pytest.fixture(scope="module")
def lqr(model):
    ctl, m, _ = build_controller("lqr", model)
    return ctl, m


@pytest.mark.parametrize("lanes", [False, True])
def test_batch_and_single_kernels_match_reference_closed_loop(lqr, lanes):
    """The scalar batch is the single flight bit for bit; the lane kernel (the default) to
    rounding; both fly the reference path's flight."""
    ctl, m = lqr
    m = replace(m, numerics=Numerics(steps_per_wingbeat=16, span_stations=8))
    spec = MonteCarloSpec(**SPEC)
    draws = [draw_flight(spec, i) for i in range(3)]
    X0 = np.array([d[0] for d in draws])
    P = m.perturbed_packed(np.array([d[1] for d in draws]), np.array([d[2] for d in draws]))
    batch = simulate_batch(m, X0, controller=ctl, n_wingbeats=4, packed=P, lanes=lanes)
    serial = simulate_batch(m, X0, controller=ctl, n_wingbeats=4, packed=P, parallel=False,
                            lanes=lanes)
    np.testing.assert_array_equal(batch.states, serial.states)
    for b in range(3):
        rec = simulate(m, X0[b], controller=ctl, n_wingbeats=4, packed=P[b])
        if lanes:
            scale = np.abs(rec.states).max(axis=0)
            assert np.all(np.abs(rec.states - batch.states[b]) <= 1e-11 * scale)
        else:
            np.testing.assert_array_equal(rec.states, batch.states[b])
        # the reference path, fed the batch's parameters, flies the same flight
        x = X0[b]
        for k in range(4):
            x, _ = wingbeat_reference(x, batch.params[b, k], P[b], m.span, 16)
            np.testing.assert_allclose(x, batch.states[b, k + 1], rtol=1e-8, atol=1e-11)


def test_same_seed_same_result_across_threads_and_chunks(tmp_path):
    a = run_montecarlo(MonteCarloSpec(**SPEC, chunk=5), tmp_path / "a")
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        b = run_montecarlo(MonteCarloSpec(**SPEC, chunk=12), tmp_path / "b")
    finally:
        numba.set_num_threads(old)
    ta = (tmp_path / "a" / "flights.csv").read_text()
    tb = (tmp_path / "b" / "flights.csv").read_text()
    assert ta == tb
    assert a["success_rate"] == b["success_rate"] and len(ta.splitlines()) == SPEC["n"] + 1
    c = run_montecarlo(MonteCarloSpec(**{**SPEC, "seed": 4}, chunk=5), tmp_path / "c")
    assert (tmp_path / "c" / "flights.csv").read_text() != ta
    assert 0.0 <= c["success_rate"] <= 1.0


def test_resume_after_interruption_loses_and_repeats_no_flight(tmp_path, monkeypatch):
    spec = MonteCarloSpec(**SPEC, chunk=3)  # one part a chunk: 3 flights of 40 wingbeats
    real = mc.run_flights
    calls = []
    crash = {"armed": True}

    def flaky(spec_json, idx):
        calls.append(idx[0])
        if idx[0] == 6 and crash["armed"]:
            crash["armed"] = False
            raise RuntimeError("simulated crash")
        return real(spec_json, idx)

    monkeypatch.setattr(mc, "run_flights", flaky)
    with pytest.raises(RuntimeError, match="simulated crash"):
        run_montecarlo(spec, tmp_path / "r")
    assert sorted(p.name for p in (tmp_path / "r" / "chunks").iterdir()) == [
        "chunk-00000-part-00000.csv", "chunk-00000.json",
        "chunk-00001-part-00000.csv", "chunk-00001.json"]
    from mfi.errors import MfiInputError

    with pytest.raises(MfiInputError, match="--resume"):
        run_montecarlo(spec, tmp_path / "r")
    with pytest.raises(MfiInputError, match="differs"):
        run_montecarlo(replace(spec, seed=9), tmp_path / "r", resume=True)
    calls.clear()
    run_montecarlo(spec, tmp_path / "r", resume=True)
    assert calls == [6, 9]  # only the missing chunks ran
    run_montecarlo(spec, tmp_path / "full")
    assert (tmp_path / "r" / "flights.csv").read_text() == \
        (tmp_path / "full" / "flights.csv").read_text()
    flights = [int(line.split(",")[0]) for line in
               (tmp_path / "r" / "flights.csv").read_text().splitlines()[1:]]
    assert flights == list(range(SPEC["n"]))


def test_resume_refuses_an_edited_preset_file(tmp_path):
    from pathlib import Path

    from mfi.errors import MfiInputError

    ref = Path(__file__).resolve().parents[1] / "src" / "mfi" / "presets" / "mfi.toml"
    preset = tmp_path / "p.toml"
    preset.write_text(ref.read_text())
    spec = MonteCarloSpec(**{**SPEC, "n": 2, "wingbeats": 3}, preset=str(preset), chunk=1)
    run_montecarlo(spec, tmp_path / "r")
    preset.write_text(ref.read_text().replace("value = 1.0e-4", "value = 1.1e-4"))
    with pytest.raises(MfiInputError, match=r"preset values mass_kg 0\.0001 -> 0\.00011"):
        run_montecarlo(spec, tmp_path / "r", resume=True)


def test_dask_backend_matches_local(tmp_path):
    distributed = pytest.importorskip("distributed")
    spec = MonteCarloSpec(**SPEC, chunk=4)
    local = run_montecarlo(spec, tmp_path / "local")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        remote = run_montecarlo(spec, tmp_path / "dask", scheduler=cluster.scheduler_address)
    assert (tmp_path / "dask" / "flights.csv").read_text() == \
        (tmp_path / "local" / "flights.csv").read_text()
    assert json.dumps(remote["failures"]) == json.dumps(local["failures"])



def test_dask_backend_matches_local_with_sensors(tmp_path):
    """Issue 20 item 5: a sensed run on a Dask cluster writes the local run's table."""
    distributed = pytest.importorskip("distributed")
    spec = MonteCarloSpec(**{**SPEC, "n": 3, "wingbeats": 6}, chunk=2, sensors="mocap")
    run_montecarlo(spec, tmp_path / "local", workers=1)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        run_montecarlo(spec, tmp_path / "dask", scheduler=cluster.scheduler_address)
    assert (tmp_path / "dask" / "flights.csv").read_text() == \
        (tmp_path / "local" / "flights.csv").read_text()

# --- faults found by a new user's trial, each reproduced before its fix ---

def test_bad_spec_values_get_one_line_errors_naming_the_flag():
    from mfi.errors import MfiInputError

    for kw, match in (({"seed": -3}, "--seed must be an integer >= 0"),
                      ({"max_attitude_deg": 1000.0}, "--max-attitude-deg must be at most 180"),
                      ({"mass_error_pct": 100.0}, "--mass-error-pct must be below 100"),
                      ({"inertia_error_pct": 150.0}, "--inertia-error-pct must be below 100"),
                      ({"max_position_mm": float("nan")}, "--max-position-mm must be finite")):
        with pytest.raises(MfiInputError, match=match.replace("finite", "a finite")):
            MonteCarloSpec(**{**SPEC, **kw})


def test_cli_montecarlo_bad_seed_and_scheduler_exit_2_and_write_nothing(tmp_path, capsys):
    from mfi.cli import main

    for args in (["--seed", "-3"], ["--scheduler", "notanaddress"]):
        out = tmp_path / "mc"
        with pytest.raises(SystemExit) as e:
            main(["montecarlo", "--n", "2", "--out", str(out), *args])
        err = capsys.readouterr().err
        assert e.value.code == 2 and err.startswith("mfi: error: ") and err.count("\n") == 1
        assert "Traceback" not in err and not out.exists()


def test_a_failed_fresh_run_leaves_nothing_behind(tmp_path, monkeypatch):
    spec = MonteCarloSpec(**{**SPEC, "n": 4, "wingbeats": 3}, chunk=2)

    def broken(spec_json, idx):
        raise RuntimeError("worker lost")

    monkeypatch.setattr(mc, "run_flights", broken)
    with pytest.raises(RuntimeError, match="worker lost"):
        run_montecarlo(spec, tmp_path / "new")
    assert not (tmp_path / "new").exists()
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "notes.txt").write_text("mine")
    with pytest.raises(RuntimeError):
        run_montecarlo(spec, tmp_path / "old")
    assert sorted(p.name for p in (tmp_path / "old").iterdir()) == ["notes.txt"]
    monkeypatch.undo()
    run_montecarlo(spec, tmp_path / "new")  # the corrected command needs no cleaning up
    assert (tmp_path / "new" / "flights.csv").is_file()


def test_two_runs_into_one_folder_do_not_mix(tmp_path, monkeypatch):
    import threading
    import time

    from mfi.errors import MfiInputError

    real = mc.run_flights

    def slow(spec_json, idx):
        time.sleep(0.3)
        return real(spec_json, idx)

    monkeypatch.setattr(mc, "run_flights", slow)
    out = tmp_path / "shared"
    errors = []

    def go(seed):
        try:
            run_montecarlo(MonteCarloSpec(**{**SPEC, "n": 4, "seed": seed, "wingbeats": 3},
                                          chunk=2), out)
        except MfiInputError as e:
            errors.append(str(e))

    first = threading.Thread(target=go, args=(1,))
    first.start()
    time.sleep(0.1)
    go(2)
    first.join()
    assert len(errors) == 1 and "another Monte Carlo run" in errors[0]
    monkeypatch.undo()
    run_montecarlo(MonteCarloSpec(**{**SPEC, "n": 4, "seed": 1, "wingbeats": 3}, chunk=4),
                   tmp_path / "alone")
    assert (out / "flights.csv").read_text() == (tmp_path / "alone" / "flights.csv").read_text()
    assert not (out / ".lock").exists()


def test_a_lock_left_by_a_dead_process_is_taken_over(tmp_path):
    import socket
    import subprocess
    import sys

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / ".lock").write_text(f"{socket.gethostname()} {dead}")
    with mio.run_lock(tmp_path / "r") as lock:
        assert lock.read_text().split()[1] == str(__import__("os").getpid())
    assert not lock.exists()


def test_recovery_counts_only_when_held_for_20_wingbeats():
    from mfi.body import hover_state
    from mfi.experiments.hover import HOLD_WINGBEATS, recovery_table

    far, near = hover_state((0.01, 0, 0)), hover_state()
    K = 60
    for enter, expect in ((K - HOLD_WINGBEATS, K - HOLD_WINGBEATS), (K - HOLD_WINGBEATS + 1, -1),
                          (K, -1), (5, 5)):
        states = np.array([far if k < enter else near for k in range(K + 1)])[None]
        assert recovery_table(states)["recovered_at"][0] == expect, enter


def test_uniform_rotations_are_uniform_on_so3():
    from mfi.body import rotation_matrix
    from mfi.experiments.montecarlo import uniform_quaternion

    rng = np.random.default_rng(8)
    q = np.array([uniform_quaternion(rng.uniform(0, 1, 3)) for _ in range(20000)])
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    # Haar measure: E[R] = 0, E[q_i^2] = 1/4, rotation angle density (1 - cos a) / pi
    assert np.abs(rotation_matrix(q).mean(axis=0)).max() < 0.02
    np.testing.assert_allclose((q ** 2).mean(axis=0), 0.25, atol=0.01)
    angle = 2 * np.arccos(np.clip(np.abs(q[:, 0]), 0, 1))
    hist, edges = np.histogram(angle, bins=10, range=(0, np.pi))
    want = np.diff(edges - np.sin(edges)) / np.pi * len(q)  # integral of (1 - cos a) / pi
    assert np.all(np.abs(hist - want) < 5 * np.sqrt(want) + 5)


def test_euler_box_draws_are_what_they_were_and_new_draws_come_last():
    from mfi.body import hover_state

    spec = MonteCarloSpec(**SPEC)
    for i in range(5):
        rng = np.random.default_rng([spec.seed, i])  # the draw order of the previous version
        pos = rng.uniform(-1, 1, 3) * spec.max_position_mm * 1e-3
        att = np.radians(rng.uniform(-1, 1, 3) * spec.max_attitude_deg)
        x, m, inertia = draw_flight(spec, i)
        np.testing.assert_array_equal(x, hover_state(pos, att))
        assert m == 1.0 + rng.uniform(-1, 1) * spec.mass_error_pct / 100
        moving = draw_flight(replace(spec, max_speed_mps=0.5, max_rate_radps=20.0), i)[0]
        np.testing.assert_array_equal(moving[[0, 1, 2, 6, 7, 8, 9]], x[[0, 1, 2, 6, 7, 8, 9]])
        assert 0 < np.abs(moving[3:6]).max() <= 0.5 and 0 < np.abs(moving[10:13]).max() <= 20
    uni = MonteCarloSpec(**{**SPEC, "attitude_sampling": "uniform"})
    assert np.linalg.norm(draw_flight(uni, 0)[0][6:10]) == pytest.approx(1.0)
    from mfi.errors import MfiInputError

    with pytest.raises(MfiInputError, match="--attitude-sampling"):
        MonteCarloSpec(**{**SPEC, "attitude_sampling": "sphere"})


# --- issue 23: damaged parts, parts kept on an interrupt, what summary.json says ---

def _small_parts(monkeypatch, flights: int, wingbeats: int) -> None:
    """Parts of ``flights`` flights at ``wingbeats`` wingbeats (tiny runs with several parts)."""
    monkeypatch.setattr(mc, "PART_WINGBEATS", flights * wingbeats)


@pytest.mark.parametrize("damage", ["cut short", "deleted", "edited", "manifest garbled"])
def test_a_damaged_part_is_flown_again_and_the_table_is_byte_identical(
        tmp_path, monkeypatch, capsys, damage):
    _small_parts(monkeypatch, 3, 5)
    args = ["montecarlo", "--n", "11", "--chunk", "7", "--wingbeats", "5", "--seed", "4"]
    assert run(capsys, *args, "--out", str(tmp_path / "ref"))[0] == 0
    ref = (tmp_path / "ref" / "flights.csv").read_bytes()
    assert len(ref.splitlines()) == 12
    out = tmp_path / "r"
    assert run(capsys, *args, "--out", str(out))[0] == 0
    chunks = out / "chunks"
    assert sorted(p.name for p in chunks.glob("*.csv")) == [  # chunk 0: 0-2, 3-5, 6; chunk 1
        "chunk-00000-part-00000.csv", "chunk-00000-part-00001.csv",
        "chunk-00000-part-00002.csv", "chunk-00001-part-00000.csv",
        "chunk-00001-part-00001.csv"]
    part = chunks / "chunk-00000-part-00001.csv"
    text = part.read_text()
    if damage == "cut short":
        part.write_text(text[:len(text) // 2])
    elif damage == "deleted":
        part.unlink()
    elif damage == "edited":  # still a well-formed table, one flight marked recovered
        lines = text.splitlines()
        cells = lines[1].split(",")
        cells[11] = "0" if cells[11] == "1" else "1"
        part.write_text("\n".join([lines[0], ",".join(cells), *lines[2:]]) + "\n")
    else:
        (chunks / "chunk-00000.json").write_text('{"parts": {"chunk-00000-part-0')
    (out / "flights.csv").write_text("stale")
    calls = []
    real = mc.run_flights

    def spy(spec_json, idx):
        calls.append(list(idx))
        return real(spec_json, idx)

    monkeypatch.setattr(mc, "run_flights", spy)
    code, _, err = run(capsys, *args, "--out", str(out), "--resume")
    assert code == 0
    warnings = [w for w in err.splitlines() if w.startswith("mfi: warning: ")]
    if damage == "manifest garbled":  # its chunk's parts are all unverifiable: flown again
        assert len(warnings) == 1 and "chunk-00000.json" in warnings[0]
        assert calls == [[0, 1, 2], [3, 4, 5], [6]]
    else:
        assert len(warnings) == 1 and str(part) in warnings[0] and "3-5" in warnings[0]
        assert calls == [[3, 4, 5]]
    assert (out / "flights.csv").read_bytes() == ref
    # a part damaged after the run finished is caught by the next --resume
    calls.clear()
    other = chunks / "chunk-00001-part-00000.csv"
    other.write_text(other.read_text()[:40])
    (out / "summary.json").unlink()
    assert run(capsys, *args, "--out", str(out), "--resume")[0] == 0
    assert calls == [[7, 8, 9]] and (out / "flights.csv").read_bytes() == ref


def test_parts_follow_the_work_and_any_parts_give_the_same_table(tmp_path, monkeypatch):
    spec = MonteCarloSpec(**SPEC, chunk=5)
    assert mc._part_size(spec) == min(5, mc.PART_WINGBEATS // SPEC["wingbeats"])
    assert mc._part_size(MonteCarloSpec(n=1000, seed=0)) == mc.PART_WINGBEATS // 200
    assert mc._part_size(MonteCarloSpec(n=1, seed=0, wingbeats=10 ** 6)) == 1
    assert [list(r) for r in mc._parts(replace(spec, chunk=250), 0)] == [list(range(12))]
    run_montecarlo(spec, tmp_path / "whole")
    _small_parts(monkeypatch, 2, SPEC["wingbeats"])
    assert [list(r) for r in mc._parts(spec, 2)] == [[10, 11]]
    run_montecarlo(spec, tmp_path / "parts")
    assert len(list((tmp_path / "parts" / "chunks").glob("*.csv"))) == 7  # 3 + 3 + 1
    assert (tmp_path / "parts" / "flights.csv").read_bytes() == \
        (tmp_path / "whole" / "flights.csv").read_bytes()


def test_an_interrupt_keeps_the_finished_parts_and_resume_flies_only_the_rest(tmp_path, capsys,
                                                                             monkeypatch):
    """A real process, a real SIGINT: exit 130, the message, the finished parts kept; then
    --resume flies the rest and writes the table of an uninterrupted run, byte for byte."""
    args = ["--n", "16", "--chunk", "4", "--wingbeats", "400", "--seed", "5"]  # 4 parts
    out = tmp_path / "r"

    # SIGINT as in a terminal even if pytest runs with it ignored
    proc = subprocess.Popen([sys.executable, "-m", "mfi.cli", "montecarlo", *args, "--out",
                             str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while not list((out / "chunks").glob("chunk-*.json")) and proc.poll() is None:
        assert time.monotonic() < deadline, "no part was stored"
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert not (out / "flights.csv").exists(), "the run ended before the interrupt"
    kept = sorted(name for m in (out / "chunks").glob("chunk-*.json")
                  for name in json.loads(m.read_text())["parts"])
    assert 1 <= len(kept) < 4
    assert err.strip().splitlines()[-1] == (
        f"mfi: interrupted; {4 * len(kept)} of 16 finished flights are kept in {out}, "
        "continue with --resume")
    assert "Traceback" not in err
    before = {p: (out / "chunks" / p).read_bytes() for p in kept}
    calls = []
    real = mc.run_flights

    def spy(spec_json, idx):
        calls.append(idx[0])
        return real(spec_json, idx)

    monkeypatch.setattr(mc, "run_flights", spy)
    code, _, err = run(capsys, "montecarlo", *args, "--out", str(out), "--resume")
    assert code == 0 and "warning" not in err, err
    assert len(calls) == 4 - len(kept)  # only the parts not kept are flown
    assert all((out / "chunks" / p).read_bytes() == b for p, b in before.items())
    run_montecarlo(MonteCarloSpec(n=16, seed=5, chunk=4, wingbeats=400), tmp_path / "ref")
    assert (out / "flights.csv").read_bytes() == (tmp_path / "ref" / "flights.csv").read_bytes()


def test_an_interrupt_before_any_part_leaves_nothing(tmp_path, monkeypatch):
    def interrupted(spec_json, idx):
        raise KeyboardInterrupt

    monkeypatch.setattr(mc, "run_flights", interrupted)
    with pytest.raises(mc.MonteCarloInterrupted) as e:
        run_montecarlo(MonteCarloSpec(**SPEC), tmp_path / "r")
    assert e.value.flights_kept == 0 and not (tmp_path / "r").exists()


def test_summary_names_the_kinematics_flown_and_no_median_when_none_recover(tmp_path, capsys):
    out = tmp_path / "r"
    code, text, _ = run(capsys, "montecarlo", "--n", "2", "--wingbeats", "3", "--out", str(out))
    assert code == 0 and "None" not in text
    assert "0.0 % of 2 flights recovered, none recovered, so no median (stroke kinematics" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["median_recovery_wingbeats"] is None
    assert summary["kinematics"] == summary["spec"]["kinematics"] == "stroke"  # lqr's default
    assert json.loads((out / "run.json").read_text())["kinematics"] is None  # resumable as before
    code, text, _ = run(capsys, "montecarlo", "--n", "2", "--wingbeats", "3", "--controller",
                        "paper", "--out", str(tmp_path / "p"), "--json")
    assert code == 0 and json.loads(text)["kinematics"] == "paper"


def test_resume_with_an_unreadable_run_json_is_a_one_line_error(tmp_path, capsys):
    args = ["montecarlo", "--n", "2", "--wingbeats", "3", "--out", str(tmp_path / "r")]
    assert run(capsys, *args)[0] == 0
    (tmp_path / "r" / "run.json").write_text('{"n": 2, "se')
    code, out, err = run(capsys, *args, "--resume")
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err.startswith("mfi: error: cannot resume") and "run.json is unreadable" in err


@pytest.mark.parametrize("flag", [("--gust", "x,1,5,0.1"), ("--raindrop", "5,4e-6,0,0,-6")])
def test_a_disturbance_after_the_flight_is_refused_before_any_flight(tmp_path, capsys,
                                                                     monkeypatch, flag):
    def never(*args, **kw):
        raise AssertionError("flew a flight of a run it must refuse")

    monkeypatch.setattr(mc, "run_flights", never)
    out = tmp_path / "mc"
    code, so, err = run(capsys, "montecarlo", "--n", "4", "--wingbeats", "5", *flag,
                        "--out", str(out))
    assert code == 2 and so == "" and err.count("\n") == 1 and "never act" in err, err
    assert not out.exists()
