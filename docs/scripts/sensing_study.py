"""The studies of docs/sensing.md ("Studies"): flying on estimates instead of the true state.

    nice -n 10 python docs/scripts/sensing_study.py --part scenario   # the paper's scenario
    nice -n 10 python docs/scripts/sensing_study.py --part basin      # Monte Carlo basin
    nice -n 10 python docs/scripts/sensing_study.py --part latency    # latency and noise
    nice -n 10 python docs/scripts/sensing_study.py --part nees       # EKF consistency
    python docs/scripts/sensing_study.py --part tables                # markdown from the JSON

Each part writes ``docs/results/sensing/<part>.json`` and prints its markdown table.  The
starts of the basin are those of ``mfi montecarlo --seed 0`` (:func:`draw_flight`: position
within +-40 mm, roll, pitch and yaw within +-60 deg, at rest), flight ``i`` seeding the sensor
noise with ``i``.  Success: recovered by the criterion of the suite (position and attitude
with motion capture or the true state; attitude and velocity for ``onboard``, which measures
no absolute position; ``mfi.sensing.metrics``).  The controller is the default LQR on the
stroke family, designed on the nominal model, 200 wingbeats per flight; where nothing measures
the absolute position (``onboard``) the default controller of such a suite, ``lqr-velocity``
(no horizontal position feedback), unless a row names another.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from scipy.stats import chi2

from mfi.body import hover_state
from mfi.control.registry import build_controller, default_controller
from mfi.experiments.hover import PAPER_ATTITUDE_DEG, PAPER_POSITION_MM, recovery_table
from mfi.experiments.montecarlo import MonteCarloSpec, draw_flight
from mfi.model import default_model
from mfi.sensing.estimators import ESTIMATORS
from mfi.sensing.metrics import estimation_error, velocity_recovery_table
from mfi.sensing.process import quat_log
from mfi.sensing.suites import get_suite
from mfi.sim import simulate, simulate_batch

OUT = Path(__file__).resolve().parents[1] / "results" / "sensing"
WINGBEATS = 200


def setup():
    """The controllers by name (``lqr``, ``lqr-velocity``) and the model they fly."""
    ctls = {}
    for name in ("lqr", "lqr-velocity"):
        ctls[name], model, _ = build_controller(name, default_model())
    return ctls, model


def ctl_for(ctls, suite, name=None):
    """The controller ``name``, or the suite's default (``mfi hover`` without --controller)."""
    return ctls[name or default_controller(None if suite.ideal else suite.sensors)]


def paper_start() -> np.ndarray:
    return hover_state(np.array(PAPER_POSITION_MM) * 1e-3, np.radians(PAPER_ATTITUDE_DEG))


def fly(ctl, model, x0, suite, estimator, seed, wingbeats=WINGBEATS, recorder=False):
    """One flight; returns a dict of its figures (and the recorder's log if asked)."""
    if suite.ideal:
        rec = simulate(model, x0, controller=ctl, n_wingbeats=wingbeats)
        est_err = None
    else:
        est = ESTIMATORS[estimator](model, list(suite.sensors), ctl)
        log = None
        if recorder:
            est = _Recorder(est)
            log = est.log
        rec = simulate(model, x0, controller=ctl, n_wingbeats=wingbeats,
                       sensors=list(suite.sensors), estimator=est, seed=seed)
        est_err = estimation_error(rec.states, rec.estimates)
    done = np.array([rec.status.ok and rec.wingbeats == wingbeats])
    pa = recovery_table(rec.states[None], done)
    out = {"status": rec.status_detail, "recovered_at": int(pa["recovered_at"][0]),
           "final_position_mm": float(pa["final_position_mm"][0]),
           "final_attitude_deg": float(pa["final_attitude_deg"][0]),
           "chatter_attitude_deg": float(pa["chatter_attitude_deg"][0])}
    if rec.wingbeats >= 1:
        av = velocity_recovery_table(rec.states[None], rec.t_s[None], done)
        out["attitude_velocity_recovered_at"] = int(np.asarray(av["recovered_at"])[0])
    if est_err is not None:
        out["estimation_error"] = est_err
    if recorder:
        out["_log"], out["_states"] = log, rec.states
    return out


class _Recorder:
    """Wraps an estimator and keeps its smooth state and covariance after each boundary."""

    def __init__(self, inner):
        self.inner, self.name, self.log = inner, inner.name, []

    def init(self):
        return self.inner.init()

    def update(self, t_s, y, u_prev, e):
        x, e = self.inner.update(t_s, y, u_prev, e)
        self.log.append((e.xbar.copy(), e.P[:12, :12].copy()))
        return x, e


def success(r: dict, criterion: str) -> bool:
    key = "recovered_at" if criterion == "position-attitude" else "attitude_velocity_recovered_at"
    return r.get(key, -1) >= 0


def criterion_of(suite_name: str) -> str:
    return "attitude-velocity" if suite_name.startswith("onboard") else "position-attitude"


def part_scenario(ctls, model) -> dict:
    rows = []
    x0 = paper_start()
    runs = [("ideal", "full-state", None, (1,)), ("ideal", "full-state", "lqr-velocity", (1,)),
            ("mocap", "ekf", None, (1, 2, 3)), ("mocap", "complementary", None, (1, 2, 3)),
            ("onboard", "ekf", None, (1, 2, 3)), ("onboard", "ekf", "lqr", (1, 2, 3)),
            ("onboard", "complementary", None, (1,))]
    for suite_name, est, cname, seeds in runs:
        suite = get_suite(suite_name)
        ctl = ctl_for(ctls, suite, cname)
        for seed in seeds:
            t = time.time()
            r = fly(ctl, model, x0, suite, est, seed)
            r.update(suite=suite_name, estimator=est, controller=ctl.name, seed=seed,
                     seconds=time.time() - t)
            rows.append(r)
            print(suite_name, est, ctl.name, seed, r["status"], r["recovered_at"],
                  r.get("attitude_velocity_recovered_at"), f"{r['seconds']:.1f}s", flush=True)
    return {"rows": rows}


def _starts(n: int) -> list[np.ndarray]:
    spec = MonteCarloSpec(n=n, seed=0)
    return [draw_flight(spec, i)[0] for i in range(n)]


def basin(ctl, model, suite, est, n, label, crit=None) -> dict:
    X0 = _starts(n)
    crit = crit or criterion_of(suite.name)
    t = time.time()
    if suite.ideal:
        b = simulate_batch(model, np.array(X0), controller=ctl, n_wingbeats=WINGBEATS)
        done = b.wingbeats == WINGBEATS
        pa = recovery_table(b.states, done)["recovered_at"]
        av = np.asarray(velocity_recovery_table(b.states, b.t_s, done)["recovered_at"])
        rec_at = pa if crit == "position-attitude" else av
        ok = rec_at >= 0
        rows = [{"recovered_at": int(k)} for k in rec_at]
        av_ok = av >= 0
    else:
        rows = [fly(ctl, model, X0[i], suite, est, seed=i) for i in range(n)]
        ok = np.array([success(r, crit) for r in rows])
        av_ok = np.array([success(r, "attitude-velocity") for r in rows])
        rec_at = np.array([r["recovered_at"] if crit == "position-attitude"
                           else r["attitude_velocity_recovered_at"] for r in rows])
    k = rec_at[ok]
    out = {"label": label, "suite": suite.name, "estimator": est, "controller": ctl.name,
           "n": n, "criterion": crit,
           "success": int(ok.sum()), "attitude_velocity_success": int(av_ok.sum()),
           "median_recovered_at": float(np.median(k)) if len(k) else None,
           "p90_recovered_at": float(np.percentile(k, 90)) if len(k) else None,
           "seconds": time.time() - t}
    print(json.dumps(out), flush=True)
    return out


def part_basin(ctls, model, n: int, n_small: int, n_onboard: int) -> dict:
    lqr, vel = ctls["lqr"], ctls["lqr-velocity"]
    res = [basin(lqr, model, get_suite("ideal"), "full-state", n, "ideal, lqr"),
           basin(lqr, model, get_suite("mocap"), "ekf", n, "mocap ekf, lqr")]
    res.append(basin(lqr, model, get_suite("mocap"), "complementary", n_small,
                     "mocap complementary, lqr"))
    res.append(basin(lqr, model, get_suite("ideal"), "full-state", n_small,
                     "ideal, lqr (same n)"))
    res.append(basin(vel, model, get_suite("ideal"), "full-state", n_onboard,
                     "ideal, lqr-velocity", crit="attitude-velocity"))
    res.append(basin(vel, model, get_suite("onboard"), "ekf", n_onboard,
                     "onboard ekf, lqr-velocity"))
    return {"rows": res}


def part_latency(ctls, model, n: int) -> dict:
    ctl = ctls["lqr"]
    base = get_suite("mocap")
    rows = []
    for lat in (0.0, 1e-3, 2e-3, 5e-3):
        s = base.with_latency(lat)
        r = basin(ctl, model, s, "ekf", n, f"latency {lat * 1e3:g} ms")
        r["paper"] = fly(ctl, model, paper_start(), s, "ekf", 1)
        r["paper"].pop("estimation_error", None)
        rows.append(r)
    for k in (1.0, 3.0, 10.0):
        s = base.with_noise(k)
        r = basin(ctl, model, s, "ekf", n, f"noise x{k:g}")
        r["paper"] = fly(ctl, model, paper_start(), s, "ekf", 1)
        rows.append(r)
    return {"rows": rows}


GROUPS = {"position": slice(0, 3), "velocity": slice(3, 6), "attitude": slice(6, 9),
          "rate": slice(9, 12)}


def part_nees(ctls, model, n: int) -> dict:
    """NEES of the EKF's handed-over state over ``n`` flights of each suite (mocap with the
    lqr, onboard with lqr-velocity) from the Monte Carlo starts, per boundary: of all 12 error
    states (the bias is left out: the gyro's random walk is inside the sensor's memory) and of
    each group of 3 against its own covariance block."""
    return {"rows": [_nees(ctls, model, "mocap", n), _nees(ctls, model, "onboard", n)]}


def _nees(ctls, model, suite_name: str, n: int) -> dict:
    from mfi.sensing.process import hover_process

    suite = get_suite(suite_name)
    ctl = ctl_for(ctls, suite)
    proc = hover_process(model, ctl)
    X0 = _starts(n)
    nees = np.full((n, WINGBEATS, 1 + len(GROUPS)), np.nan)
    for i in range(n):
        r = fly(ctl, model, X0[i], suite, "ekf", seed=i, recorder=True)
        for k, (xbar, P) in enumerate(r["_log"]):
            xs = proc.smooth(r["_states"][k], 0.0)
            d = np.r_[xs[0:6] - xbar[0:6],
                      quat_log(_qmul(np.r_[xbar[6], -xbar[7:10]], xs[6:10])),
                      xs[10:13] - xbar[10:13]]
            nees[i, k, 0] = d @ np.linalg.solve(P, d)
            for g, sl in enumerate(GROUPS.values()):
                nees[i, k, 1 + g] = d[sl] @ np.linalg.solve(P[sl, sl], d[sl])
    lo, hi = chi2.ppf([0.025, 0.975], n * 12) / n
    lo3, hi3 = chi2.ppf([0.025, 0.975], n * 3) / n
    avg = np.nanmean(nees, axis=0)
    windows = {}
    for a, b in ((1, 10), (10, 40), (40, 100), (100, WINGBEATS)):
        seg = avg[a:b]
        windows[f"{a}-{b}"] = {
            "mean_nees": float(np.nanmean(seg[:, 0])),
            "within_bounds": float(np.mean((seg[:, 0] >= lo) & (seg[:, 0] <= hi))),
            **{g: float(np.nanmean(seg[:, 1 + j])) for j, g in enumerate(GROUPS)}}
    out = {"suite": suite_name, "controller": ctl.name, "n": n, "dim": 12,
           "bounds": [float(lo), float(hi)], "group_bounds": [float(lo3), float(hi3)],
           "windows": windows, "avg_nees": avg[:, 0].tolist()}
    print(json.dumps({k: v for k, v in out.items() if k != "avg_nees"}), flush=True)
    return out


def _qmul(a, b):
    from mfi.sensing.channel import quat_multiply

    return quat_multiply(a, b)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("scenario", "basin", "latency", "nees", "tables"),
                    required=True)
    ap.add_argument("--n", type=int, default=100, help="flights of the mocap basin")
    ap.add_argument("--n-small", type=int, default=20,
                    help="flights of the latency, noise and NEES studies")
    ap.add_argument("--n-onboard", type=int, default=100, help="flights of the onboard basin")
    a = ap.parse_args()
    if a.part == "tables":
        print(tables())
        return
    ctls, model = setup()
    t = time.time()
    if a.part == "scenario":
        res = part_scenario(ctls, model)
    elif a.part == "basin":
        res = part_basin(ctls, model, a.n, a.n_small, a.n_onboard)
    elif a.part == "latency":
        res = part_latency(ctls, model, a.n_small)
    else:
        res = part_nees(ctls, model, a.n_small)
    res["seconds"] = time.time() - t
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / f"{a.part}.json").write_text(json.dumps(res, indent=1, default=_jsonable))


def _k(v) -> str:
    return "–" if v is None or v < 0 else f"{v:g}"


def tables() -> str:
    """The markdown tables of docs/sensing.md from the parts' JSON files."""
    out = []
    f = OUT / "scenario.json"
    if f.exists():
        out += ["| suite | estimator | controller | seed | status | recovered (position, "
                "attitude) at wingbeat | attitude and velocity at | final position [mm] | "
                "final attitude [deg] | RMS error: position [mm], velocity [mm/s], attitude "
                "[deg], rate [rad/s] |", "|---|---|---|---|---|---|---|---|---|---|"]
        for r in json.loads(f.read_text())["rows"]:
            e = r.get("estimation_error")
            err = "–" if not e else (
                f"{e['position_mm']['rms']:.3g}, {1e3 * e['velocity_mps']['rms']:.3g}, "
                f"{e['attitude_deg']['rms']:.3g}, {e['rate_radps']['rms']:.3g}")
            out.append(f"| {r['suite']} | {r['estimator']} | {r['controller']} | {r['seed']} | "
                       f"{r['status']} | "
                       f"{_k(r['recovered_at'])} | {_k(r.get('attitude_velocity_recovered_at'))}"
                       f" | {r['final_position_mm']:.3g} | {r['final_attitude_deg']:.3g} | "
                       f"{err} |")
        out.append("")
    for part in ("basin", "latency"):
        f = OUT / f"{part}.json"
        if not f.exists():
            continue
        out += ["| flights | criterion | n | recovered | median (90th pct) wingbeat | "
                "paper's scenario: recovered at |", "|---|---|---|---|---|---|"]
        for r in json.loads(f.read_text())["rows"]:
            med = "–" if r["median_recovered_at"] is None else (
                f"{r['median_recovered_at']:g} ({r['p90_recovered_at']:g})")
            paper = _k(r["paper"]["recovered_at"]) if "paper" in r else ""
            out.append(f"| {r['label']} | {r['criterion']} | {r['n']} | {r['success']} | "
                       f"{med} | {paper} |")
        out.append("")
    f = OUT / "nees.json"
    if f.exists():
        for r in json.loads(f.read_text())["rows"]:
            lo, hi = r["bounds"]
            lo3, hi3 = r["group_bounds"]
            out += [f"{r['suite']} ({r['controller']}): 95 % bounds of the average NEES "
                    f"({r['n']} flights): [{lo:.2f}, {hi:.2f}] for the 12 states, "
                    f"[{lo3:.2f}, {hi3:.2f}] for a group of 3", "",
                    "| wingbeats | average NEES (12) | share within the bounds | position | "
                    "velocity | attitude | rate |", "|---|---|---|---|---|---|---|"]
            for w, v in r["windows"].items():
                out.append(f"| {w} | {v['mean_nees']:.2f} | {100 * v['within_bounds']:.0f} % "
                           f"| " + " | ".join(f"{v[g]:.2f}" for g in GROUPS) + " |")
            out.append("")
    return "\n".join(out)


def _jsonable(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.integer | np.floating):
        return o.item()
    raise TypeError(type(o))


if __name__ == "__main__":
    main()
