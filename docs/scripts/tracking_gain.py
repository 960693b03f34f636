"""Does the tracking LQR need a gain scheduled on speed? (docs/tracking.md, "Gain")

Flies straight lines (``mfi track --trajectory line``, 0.9 m, speed ramp 0.6 s) at 1 and 2 m/s
under the tracking law twice: with the hover LQR's gain (what ``mfi track`` flies) and with the
gain designed the same way (the family's LQR weights) on the wingbeat map linearised about the
forward-flight orbit at the cruise speed (:func:`mfi.sim.forward.linearize_moving`).  Prints a
Markdown table and writes it with the numbers as JSON under ``--out``.

    python docs/scripts/tracking_gain.py [--out mfi-out/tracking_gain]
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from mfi.control.lqr import design_lqr
from mfi.control.tracking import TrackingController
from mfi.control.trajectory import make_trajectory
from mfi.controllers import lqr_weights
from mfi.experiments.track import build_tracking, run_track
from mfi.identify import RHO_FREQUENCY
from mfi.model import default_model
from mfi.sim.forward import CONTINUATION_STEP_MPS, find_forward_trim, linearize_moving

SPEEDS_MPS = (1.0, 2.0)


def _forward_trim(model, speed):
    g = None
    for s in np.arange(CONTINUATION_STEP_MPS, speed + 1e-9, CONTINUATION_STEP_MPS):
        ft = find_forward_trim(model, (s, 0.0, 0.0), guess=g, check_limits=False)
        g = ft.trim
    return ft


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("mfi-out/tracking_gain"))
    args = ap.parse_args()
    rows = []
    for speed in SPEEDS_MPS:
        traj = make_trajectory("line", speed_mps=speed, length_m=0.9, ramp_s=0.6)
        ctl, m, f0, table = build_tracking(default_model(), traj)
        lin = linearize_moving(m, _forward_trim(m, speed))
        at_speed = design_lqr(lin, f0, RHO_FREQUENCY, weights=lqr_weights(ctl.kinematics),
                              kinematics=ctl.kinematics)
        change = float(np.abs(at_speed.K - ctl.lqr.K).max() / np.abs(ctl.lqr.K).max())
        for gain, c in (("hover", ctl), ("at speed", TrackingController(
                lqr=replace(ctl.lqr, K=at_speed.K), trajectory=traj, table=table))):
            res = run_track(c, m, f0)
            rows.append({"speed_mps": speed, "gain": gain, "status": res.status,
                         "gain_change": change, **res.metrics})
    lines = ["| speed [m/s] | gain | RMS after the ramp [mm] | max [mm] | saturated | status |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['speed_mps']:g} | {r['gain']} | {r['rms_after_lap_mm']:.3f} | "
                     f"{r['max_mm']:.3f} | {100 * r['saturated_fraction']:.1f} % | "
                     f"{r['status']} |")
    for s in SPEEDS_MPS:
        ch = next(r["gain_change"] for r in rows if r["speed_mps"] == s)
        lines.append(f"\nlargest gain change at {s:g} m/s: {100 * ch:.1f} % of the largest gain")
    text = "\n".join(lines)
    print(text)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "table.md").write_text(text + "\n")
    (args.out / "tracking_gain.json").write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
