"""``mfi results``: the paper's scenario under every controller, side by side (docs/results.md)."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

from mfi.controllers import STUDY_RUNS, build_controller
from mfi.experiments.hover import PAPER_ATTITUDE_DEG, PAPER_POSITION_MM, run_hover, write_hover
from mfi.io import claim_output, write_json_atomic, write_text_atomic
from mfi.model import Model
from mfi.sensing.suites import sensing_setup

__all__ = ["compare_controllers", "hover_meta", "RUNS"]

#: (controller, kinematics, output folder) of each row: the recovery studies' rows
#: (:data:`mfi.controllers.STUDY_RUNS`).
RUNS = list(STUDY_RUNS)


def hover_meta(model: Model, wingbeats: int, fly_model: Model, controller) -> dict:
    """The ``meta`` of :func:`~mfi.experiments.hover.write_hover` for a flight of the paper's
    scenario in still air on the true state: the keys ``mfi hover`` writes into hover.json."""
    sense = sensing_setup("ideal", None, fly_model, controller)
    return {"preset": model.preset.name, "preset_path": model.preset.path,
            "wingbeats": wingbeats, "position_mm": list(PAPER_POSITION_MM),
            "attitude_deg": list(PAPER_ATTITUDE_DEG), "seed": 0, "disturbance": None,
            "sensing": {**sense.to_json(), "recovery_criterion": "position-attitude",
                        "estimation_error": None}}


def compare_controllers(model: Model, out_dir: str | Path, wingbeats: int = 200) -> dict:
    """Fly the paper's scenario with each controller; write figures, ``table.md``, JSON."""
    d = claim_output(out_dir, "results")
    rows, table = [], [
        "| controller | kinematics | recovered at wingbeat | time [ms] | final error [mm, deg] | "
        "chatter, last 50 [mm, deg] | wingbeats with a saturated input | status |",
        "|---|---|---|---|---|---|---|---|"]
    for name, kin, folder in RUNS:
        ctl, m, f0 = build_controller(name, model, kinematics=kin)
        res = run_hover(ctl, m, wingbeats, f0_hz=f0)
        # hover.json as mfi hover writes it, so that `mfi animate <out>/<folder>` works
        files = write_hover(res, d / folder, meta=hover_meta(model, wingbeats, m, ctl))
        met = res.metrics
        k = met.recovered_at_wingbeat
        rows.append({"controller": name, "roll_parameterization": res.roll_parameterization,
                     **asdict(met), "status": res.status, **files})
        when = ("not recovered | –" if k is None else f"{k} | {met.recovered_at_s * 1e3:.0f}")
        chatter = ("n/a (shorter than the window)" if met.chatter_position_mm is None else
                   f"{met.chatter_position_mm:.2f}, {met.chatter_attitude_deg:.2f}")
        table.append(f"| `{name}` | {res.roll_parameterization} | {when} | "
                     f"{met.final_position_error_mm:.2f}, {met.final_attitude_error_deg:.2f} | "
                     f"{chatter} | "
                     f"{met.saturated_fraction * 100:.1f} % | {res.status} |")
    write_text_atomic(d / "table.md", "\n".join(table) + "\n")
    write_json_atomic(d / "results.json", {"preset": model.preset.name, "controllers": rows})
    return {"table": str(d / "table.md"), "controllers": rows}
