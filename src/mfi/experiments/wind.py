"""The wind study (``mfi wind``): how much wind, gust, turbulence and rain the hover holds.

For each built-in LQR configuration (``lqr`` on the ``stroke`` kinematics, the default, and on
``antisymmetric``), flying from hover at rest at the origin on the reference preset:

1. **Steady wind.**  From each of 8 horizontal directions (the air moving towards 0, 45, ...,
   315 deg from +x, counter-clockwise seen from above) and from above (``down``: the air moves
   down) and below (``up``), the largest speed held, by bisection to ``tol_mps`` up to
   ``top_mps``: held = the flight does not diverge and ends within ``radius_mm`` of the hover
   point after ``wingbeats`` wingbeats (:func:`wind_held`, which ``docs/scripts/
   kinematics_study.py`` uses too).  The bisection assumes that what is held at a speed is held
   below it, and that still air is held.
2. **1-cosine gusts** along +x (horizontal) and -z (from above): for each amplitude and
   duration, starting ``gust_start_s`` (0.5 s, after the start transient) into the flight,
   whether the flight survives (the same criterion) and its peak excursion from the hover point
   from the gust's start on.
3. **Turbulence**: Dryden, the same ``sigma`` and scale length on every axis, advected at the
   assumed 0.5 m/s of still air (:data:`mfi.disturbances.spec.STILL_AIR_ADVECTION_MPS`); for
   each sigma ``flights`` Monte Carlo flights through :func:`mfi.sim.simulate_batch`, flight
   ``i`` with its own realisation seeded from ``(seed, i)``
   (:meth:`mfi.disturbances.spec.DisturbanceSpec.wind`): the success rate and the RMS position
   error over the whole flight (mean and median over the flights that did not diverge).
4. **A raindrop**: one 2 mm drop (4.19 mg) at its terminal speed, 6.49 m/s, hitting the hovering
   vehicle at ``drop_t_s`` (0.5 s; :mod:`mfi.disturbances.rain`), falling vertically and
   slanted (2 m/s horizontal, as in a wind): the peak excursion after the hit and the recovery
   time, from the hit until the recovery criterion of :mod:`mfi.experiments.hover` (2 mm,
   3 deg, held 20 wingbeats) holds to the end.

The same flight in still air is the baseline (``still_air``): the start from hover at rest is
not exactly on the hover orbit, so it has a small start transient of its own.

The paper's controllers (``paper``, ``paper-monotone``) are left out: they do not hold hover
even in still air (``docs/results.md``), so a wind threshold is not defined for them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from mfi.body import hover_state
from mfi.controllers import build_controller
from mfi.disturbances import OneMinusCosineGust, SteadyWind
from mfi.disturbances.rain import DROP_MASS_KG, DROP_SPEED_MPS, drop_impulse
from mfi.disturbances.spec import STILL_AIR_ADVECTION_MPS, DisturbanceSpec
from mfi.errors import MfiInputError
from mfi.io import claim_output, write_json_atomic
from mfi.model import default_model
from mfi.slots import POS

__all__ = ["WIND_DIRECTIONS", "WindStudyConfig", "bisect_threshold", "held_in_steady_wind",
           "wind_held", "run_wind_study", "write_wind_study", "tables", "CONFIGURATIONS",
           "study_size"]

#: Directions the wind blows towards: azimuth from +x (W), and straight up and down.
WIND_DIRECTIONS = {f"{a}°": (np.cos(np.radians(a)), np.sin(np.radians(a)), 0.0)
                   for a in range(0, 360, 45)} | {"up": (0.0, 0.0, 1.0), "down": (0.0, 0.0, -1.0)}

#: The built-in LQR configurations: (controller, kinematics).
CONFIGURATIONS = (("lqr", "stroke"), ("lqr", "antisymmetric"))


def bisect_threshold(holds: Callable[[np.ndarray], np.ndarray], n: int, top: float,
                     tol: float) -> np.ndarray:
    """The largest value in ``[0, top]`` for which ``holds`` is true, for ``n`` problems at once.

    ``holds(values (n,)) -> bool (n,)`` is evaluated once at ``top`` (where it holds, the answer
    is ``top``) and then on the midpoints ``ceil(log2(top / tol))`` times, until every bracket
    is ``top / 2**k <= tol`` wide (a fixed count, so that the work is known in advance, and
    rounding in ``hi - lo`` cannot add a batch); the answer is the bracket's lower end (0 where
    nothing above 0 holds). ``holds`` is assumed monotone (true below a threshold, false
    above) and true at 0.
    """
    lo, hi = np.zeros(n), np.full(n, float(top))
    at_top = np.asarray(holds(hi), dtype=bool)
    for _ in range(_evaluations(top, tol) - 1):
        mid = 0.5 * (lo + hi)
        ok = np.asarray(holds(mid), dtype=bool)
        lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
    return np.where(at_top, float(top), lo)


def _fly(ctl, model, X0, n, wind=None, impulses=None):
    from mfi.sim import simulate_batch  # lazy: start-up time

    return simulate_batch(model, np.asarray(X0), controller=ctl, n_wingbeats=n, wind=wind,
                          impulses=impulses)


def _ok_within(res, radius_m: float) -> np.ndarray:
    return np.array([s.ok for s in res.status]) & \
        (np.linalg.norm(res.states[:, -1, POS], axis=1) <= radius_m)


def held_in_steady_wind(ctl, model, speeds, directions, wingbeats: int = 300,
                        radius_m: float = 0.02) -> np.ndarray:
    """Whether each flight from hover in ``SteadyWind(speed * direction)`` is held (one batch)."""
    dirs = [np.asarray(d, dtype=float) for d in directions]
    winds = [SteadyWind(tuple(float(s) * d)) for s, d in zip(speeds, dirs, strict=True)]
    res = _fly(ctl, model, np.tile(hover_state(), (len(dirs), 1)), wingbeats, winds)
    return _ok_within(res, radius_m)


def wind_held(ctl, model, directions: dict | None = None, top_mps: float = 2.0,
              tol_mps: float = 0.05, wingbeats: int = 300, radius_m: float = 0.02,
              progress: Callable[[int, int], None] | None = None) -> dict:
    """The largest steady wind [m/s] held from each direction (bisection, module docstring).

    ``progress(done, total)`` is called after each of the bisection's batches.
    """
    directions = WIND_DIRECTIONS if directions is None else directions
    dirs = list(directions.values())
    total = _evaluations(top_mps, tol_mps)
    done = [0]

    def holds(speeds):
        ok = held_in_steady_wind(ctl, model, speeds, dirs, wingbeats, radius_m)
        done[0] += 1
        if progress:
            progress(done[0], total)
        return ok

    lo = bisect_threshold(holds, len(dirs), top_mps, tol_mps)
    return {k: round(float(v), 3) for k, v in zip(directions, lo, strict=True)}


@dataclass(frozen=True)
class WindStudyConfig:
    """What the study flies (module docstring); the defaults are the documented study."""

    configurations: tuple = CONFIGURATIONS
    directions: tuple = tuple(WIND_DIRECTIONS)
    top_mps: float = 2.0
    tol_mps: float = 0.05
    wingbeats: int = 300
    radius_mm: float = 20.0
    gust_axes: tuple = ("x", "-z")
    gust_amplitudes_mps: tuple = (0.5, 1.0, 2.0)
    gust_durations_s: tuple = (0.02, 0.1)
    gust_start_s: float = 0.5
    sigmas_mps: tuple = (0.1, 0.3, 0.5)
    turbulence_length_m: float = 0.02
    flights: int = 100
    seed: int = 0
    drop_t_s: float = 0.5
    preset: str = "mfi"


def _peak_mm(res, t0_s: float) -> np.ndarray:
    """Largest distance [mm] from the hover point from ``t0_s`` on, per flight."""
    r = np.linalg.norm(res.states[:, :, POS], axis=2)
    return np.where(res.t_s >= t0_s, r, 0.0).max(axis=1) * 1e3


def _rms_mm(res) -> np.ndarray:
    """RMS distance [mm] from the hover point over each whole flight."""
    return np.sqrt(np.sum(res.states[:, :, POS] ** 2, axis=2).mean(axis=1)) * 1e3


def _still_air(ctl, model, cfg: WindStudyConfig) -> dict:
    """The baseline: the flight from hover at rest in still air, measured as the others are."""
    res = _fly(ctl, model, hover_state()[None], cfg.wingbeats)
    t0 = min(cfg.gust_start_s, cfg.drop_t_s)
    return {"status": res.status_detail[0],
            "final_position_mm": round(float(np.linalg.norm(res.states[0, -1, POS]) * 1e3), 4),
            "peak_excursion_mm_from_disturbance_start": round(float(_peak_mm(res, t0)[0]), 4),
            "rms_position_mm": round(float(_rms_mm(res)[0]), 4)}


def _gusts(ctl, model, cfg: WindStudyConfig) -> list[dict]:
    cases = [(a, amp, d) for a in cfg.gust_axes for amp in cfg.gust_amplitudes_mps
             for d in cfg.gust_durations_s]
    winds = [OneMinusCosineGust(amp, duration_s=d, t0_s=cfg.gust_start_s, axis=a)
             for a, amp, d in cases]
    res = _fly(ctl, model, np.tile(hover_state(), (len(cases), 1)), cfg.wingbeats, winds)
    ok = _ok_within(res, cfg.radius_mm * 1e-3)
    peak = _peak_mm(res, cfg.gust_start_s)
    return [{"axis": a, "amplitude_mps": amp, "duration_s": d, "survived": bool(ok[j]),
             "peak_excursion_mm": round(float(peak[j]), 3), "status": res.status_detail[j]}
            for j, (a, amp, d) in enumerate(cases)]


def _turbulence(ctl, model, cfg: WindStudyConfig, progress=None) -> list[dict]:
    out = []
    for i, sigma in enumerate(cfg.sigmas_mps):
        if progress:
            progress(f"turbulence sigma {sigma:g} m/s ({i + 1} of {len(cfg.sigmas_mps)}), "
                     f"{cfg.flights} flights")
        spec = DisturbanceSpec(turbulence=(sigma, cfg.turbulence_length_m), seed=cfg.seed)
        winds = [spec.wind(flight=i) for i in range(cfg.flights)]
        res = _fly(ctl, model, np.tile(hover_state(), (cfg.flights, 1)), cfg.wingbeats, winds)
        ok = _ok_within(res, cfg.radius_mm * 1e-3)
        completed = np.array([s.ok for s in res.status])
        good = _rms_mm(res)[completed]
        out.append({"sigma_mps": sigma, "length_m": cfg.turbulence_length_m,
                    "advection_mps": spec.advection_mps, "flights": cfg.flights,
                    "success_rate": float(ok.mean()), "not_diverged": int(completed.sum()),
                    "rms_position_mm_mean": round(float(good.mean()), 3) if len(good) else None,
                    "rms_position_mm_median": round(float(np.median(good)), 3)
                    if len(good) else None})
    return out


def _raindrop(ctl, model, cfg: WindStudyConfig) -> list[dict]:
    from mfi.experiments.hover import recovery_table  # lazy: start-up time

    cases = {"vertical": (0.0, 0.0, -DROP_SPEED_MPS), "slanted": (2.0, 0.0, -DROP_SPEED_MPS)}
    imps = [[drop_impulse(cfg.drop_t_s, DROP_MASS_KG, u)] for u in cases.values()]
    res = _fly(ctl, model, np.tile(hover_state(), (len(cases), 1)), cfg.wingbeats,
               impulses=imps)
    tab = recovery_table(res.states, np.array([s.ok for s in res.status]))
    m = model.preset.body.mass
    peak = _peak_mm(res, cfg.drop_t_s)
    out = []
    for j, (name, u) in enumerate(cases.items()):
        k = int(tab["recovered_at"][j])
        t = res.t_s[j]
        hit = int(np.searchsorted(t, cfg.drop_t_s))  # first boundary at or after the hit
        rec_s = None if k < 0 else max(0.0, float(t[max(k, hit)] - cfg.drop_t_s))
        J = np.array(imps[j][0].J_w)
        out.append({"drop": name, "mass_kg": DROP_MASS_KG, "velocity_mps": list(u),
                    "delta_v_mps": round(float(np.linalg.norm(J) / m), 4),
                    "peak_excursion_mm": round(float(peak[j]), 3),
                    "recovery_s": None if rec_s is None else round(rec_s, 4),
                    "recovery_wingbeats": None if k < 0 else max(0, k - hit),
                    "status": res.status_detail[j]})
    return out


#: Rounding allowed in ``log2(top / tol)`` when it is a whole number.
_LOG2_SLACK = 1e-9


def _check_long_enough(ctl, cfg: WindStudyConfig) -> None:
    """The flights must outlast the gusts' start and the drop's hit: at the controller's
    highest frequency a flight of ``cfg.wingbeats`` is at its shortest."""
    last = max(cfg.gust_start_s, cfg.drop_t_s)
    f_max = float(ctl.hi[3])
    if cfg.wingbeats / f_max <= last:
        need = math.floor(last * f_max) + 1
        raise MfiInputError(f"--wingbeats {cfg.wingbeats} is too short for the wind study: its "
                            f"flights may end after {cfg.wingbeats / f_max:.3g} s, before the "
                            f"gusts and the raindrop come at {last:g} s; give --wingbeats "
                            f"{need} or more")


def _evaluations(top: float, tol: float) -> int:
    """Batches :func:`bisect_threshold` flies: one at ``top``, then halvings down to ``tol``
    (an exact power of two, ``top / tol = 2**k``, needs ``k``: the slack absorbs rounding)."""
    return 1 + max(0, math.ceil(math.log2(top / tol) - _LOG2_SLACK))


def study_size(cfg: WindStudyConfig) -> tuple[int, int]:
    """``(flights, largest batch)``: the flights the study flies in all (each of
    ``cfg.wingbeats``) and the most it holds in memory at once (one batch)."""
    evaluations = _evaluations(cfg.top_mps, cfg.tol_mps)
    gusts = len(cfg.gust_axes) * len(cfg.gust_amplitudes_mps) * len(cfg.gust_durations_s)
    drops = 2
    per_configuration = (evaluations * len(cfg.directions) + 1 + gusts
                         + len(cfg.sigmas_mps) * cfg.flights + drops)
    return (len(cfg.configurations) * per_configuration,
            max(len(cfg.directions), gusts, cfg.flights, drops))


def run_wind_study(cfg: WindStudyConfig = WindStudyConfig(),
                   progress: Callable[[str], None] | None = None) -> dict:
    """Fly the study (module docstring); returns its JSON-ready results."""

    base = default_model(cfg.preset)
    dirs = {k: WIND_DIRECTIONS[k] for k in cfg.directions}
    rows = []
    built = []
    for controller, kinematics in cfg.configurations:  # every check before any flight
        if progress:
            progress(f"{controller} ({kinematics}): building the controller")
        built.append((controller, kinematics,
                      *build_controller(controller, base, kinematics=kinematics)))
        _check_long_enough(built[-1][2], cfg)
    for controller, kinematics, ctl, model, f0 in built:
        name = f"{controller} ({kinematics})"

        def note(msg: str, name=name) -> None:
            if progress:
                progress(f"{name}: {msg}")

        note("steady wind")
        held = wind_held(ctl, model, dirs, cfg.top_mps, cfg.tol_mps, cfg.wingbeats,
                         cfg.radius_mm * 1e-3, progress=lambda k, n: note(
                             f"steady wind, bisection batch {k} of {n} done"))
        row = {"configuration": name, "controller": controller, "kinematics": kinematics,
               "f0_hz": f0, "wind_held_mps": held}
        note("still air and gusts")
        row["still_air"] = _still_air(ctl, model, cfg)
        row["gusts"] = _gusts(ctl, model, cfg)
        row["turbulence"] = _turbulence(ctl, model, cfg, note)
        note("raindrop")
        row["raindrop"] = _raindrop(ctl, model, cfg)
        rows.append(row)
    return {"config": asdict(cfg), "still_air_advection_mps": STILL_AIR_ADVECTION_MPS,
            "skipped": {"paper": "does not hold hover in still air",
                        "paper-monotone": "does not hold hover in still air"},
            "results": rows}


def tables(study: dict) -> str:
    """The study's results as Markdown tables."""
    rows = study["results"]
    cfg = study["config"]
    dirs = list(rows[0]["wind_held_mps"]) if rows else []
    t = [f"Largest steady wind held [m/s] (bisection to {cfg['tol_mps']:g} m/s, up to "
         f"{cfg['top_mps']:g} m/s; within {cfg['radius_mm']:g} mm after {cfg['wingbeats']} "
         "wingbeats):", "", "| configuration | " + " | ".join(dirs) + " |",
         "|---|" + "---|" * len(dirs)]
    for r in rows:
        t.append(f"| {r['configuration']} | " + " | ".join(
            f"{v:.2f}" for v in r["wind_held_mps"].values()) + " |")
    t += ["", f"1-cosine gusts from {cfg['gust_start_s']:g} s: survived, peak excursion [mm]:",
          "", "| configuration | axis | amplitude [m/s] | " + " | ".join(
              f"d = {d:g} s" for d in cfg["gust_durations_s"]) + " |",
          "|---|---|---|" + "---|" * len(cfg["gust_durations_s"])]
    for r in rows:
        for axis in cfg["gust_axes"]:
            for amp in cfg["gust_amplitudes_mps"]:
                cells = []
                for d in cfg["gust_durations_s"]:
                    g = next(g for g in r["gusts"] if g["axis"] == axis and
                             g["amplitude_mps"] == amp and g["duration_s"] == d)
                    cells.append(f"{'yes' if g['survived'] else 'no'}, "
                                 f"{g['peak_excursion_mm']:.1f}")
                t.append(f"| {r['configuration']} | {axis} | {amp:g} | " + " | ".join(cells)
                         + " |")
    t += ["", "Baseline, still air: final position, peak excursion from the disturbances' start, "
          "RMS position over the flight [mm]:", "", "| configuration | final | peak | RMS |",
          "|---|---|---|---|"]
    for r in rows:
        b = r["still_air"]
        t.append(f"| {r['configuration']} | {b['final_position_mm']:.3f} | "
                 f"{b['peak_excursion_mm_from_disturbance_start']:.3f} | "
                 f"{b['rms_position_mm']:.3f} |")
    t += ["", f"Dryden turbulence (L = {cfg['turbulence_length_m']:g} m on every axis, "
          f"advected at {study['still_air_advection_mps']:g} m/s), {cfg['flights']} flights "
          "per sigma:", "", "| configuration | sigma [m/s] | success | did not diverge | RMS "
          "position error [mm] of those, mean (median) |", "|---|---|---|---|---|"]
    for r in rows:
        for u in r["turbulence"]:
            rms = "–" if u["rms_position_mm_mean"] is None else \
                f"{u['rms_position_mm_mean']:.2f} ({u['rms_position_mm_median']:.2f})"
            t.append(f"| {r['configuration']} | {u['sigma_mps']:g} | "
                     f"{u['success_rate'] * 100:.0f} % | {u['not_diverged']} | {rms} |")
    t += ["", f"One 2 mm raindrop ({DROP_MASS_KG * 1e6:.2f} mg) at {DROP_SPEED_MPS:g} m/s, "
          f"hitting at {cfg['drop_t_s']:g} s:", "", "| configuration | drop | velocity change "
          "[m/s] | peak excursion [mm] | recovery [ms] (wingbeats) |", "|---|---|---|---|---|"]
    for r in rows:
        for d in r["raindrop"]:
            rec = "not recovered" if d["recovery_s"] is None else \
                f"{d['recovery_s'] * 1e3:.0f} ({d['recovery_wingbeats']})"
            t.append(f"| {r['configuration']} | {d['drop']} | {d['delta_v_mps']:.3f} | "
                     f"{d['peak_excursion_mm']:.2f} | {rec} |")
    return "\n".join(t) + "\n"


def write_wind_study(study: dict, out_dir: str | Path) -> dict[str, str]:
    """Write ``wind.json``, ``wind.md`` (the tables) and ``wind.png`` into ``out_dir``."""
    from mfi import plotting  # lazy: start-up time

    d = claim_output(out_dir, "wind")
    files = {"json": str(write_json_atomic(d / "wind.json", study))}
    md = d / "wind.md"
    md.write_text(tables(study))
    files["tables"] = str(md)
    files["figure"] = str(plotting.save(plotting.wind_figure(study), d / "wind.png"))
    return files
