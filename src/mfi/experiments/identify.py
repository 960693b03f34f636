"""Paper Figs. 4-6: the identified torque and lift maps, and their check in free flight."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mfi.body import hover_state
from mfi.identify import IdentifiedModel
from mfi.io import claim_output, write_json_atomic
from mfi.model import Model
from mfi.sim import simulate

__all__ = ["Validation", "validate_free_flight", "nrmse", "write_identify", "summary_json",
           "write_authority"]

AXES = ("roll", "pitch", "yaw")


def nrmse(simulated: np.ndarray, predicted: np.ndarray) -> float:
    """``RMS(predicted - simulated) / RMS(simulated)`` over samples."""
    return float(np.sqrt(np.mean((predicted - simulated) ** 2) / np.mean(simulated ** 2)))


@dataclass(frozen=True)
class Validation:
    """Paper Fig. 6: mean torques per wingbeat in free flight against the map's prediction.

    Attributes
    ----------
    params : (N, 4) random parameters per wingbeat.  simulated, predicted : (N, 3) mean
    ``(roll, pitch, yaw)`` torques [N m].  nrmse : per axis.  status : flight status.
    """

    params: np.ndarray
    simulated: np.ndarray
    predicted: np.ndarray
    nrmse: dict
    status: str


def validate_free_flight(model: Model, ident: IdentifiedModel, n_wingbeats: int = 40,
                         seed: int = 0) -> Validation:
    """Free flight from rest with random ``(alpha_r, alpha_l, gamma)`` at ``f0`` each wingbeat."""
    rng = np.random.default_rng(seed)
    U = np.column_stack([rng.uniform(-1, 1, (n_wingbeats, 3)), np.full(n_wingbeats, ident.f0_hz)])
    rec = simulate(model, hover_state(), U)
    sim = rec.mean_wrench_b[:, 3:6]
    pred = ident.torque_map.predict(rec.params)
    return Validation(params=rec.params, simulated=sim, predicted=pred,
                      nrmse={a: nrmse(sim[:, k], pred[:, k]) for k, a in enumerate(AXES)},
                      status=rec.status_detail)


def summary_json(model: Model, ident: IdentifiedModel, val: Validation) -> dict:
    """The JSON object of ``mfi identify --json``."""
    tm = ident.torque_map
    return {"preset": model.preset.name, "preset_parameters": model.preset.summary(),
            "roll_parameterization": ident.roll_parameterization, "f0_hz": ident.f0_hz,
            "lift_constant_N_per_Hz2": ident.lift_constant,
            "torque_map": {"a11": tm.a11, "a12": tm.a12, "a21": tm.a21, "a22": tm.a22,
                           "c": tm.c, "r2": tm.r2, "delta_max_Nm": tm.delta_max_Nm},
            "roll_torque_samples": ident.roll_samples(0.1), "coupling": ident.coupling,
            "fig6_nrmse": val.nrmse}


def write_identify(model: Model, ident: IdentifiedModel, val: Validation,
                   out_dir: str | Path) -> dict[str, str]:
    """Write ``fig4.png``, ``fig5.png``, ``fig6.png`` and ``identified.json`` into ``out_dir``."""
    from mfi import plotting  # lazy: start-up time

    d = claim_output(out_dir, "identify")
    files = {
        "fig4": plotting.save(plotting.lift_roll_figure(ident, model), d / "fig4.png"),
        "fig5": plotting.save(plotting.pitch_yaw_figure(ident), d / "fig5.png"),
        "fig6": plotting.save(plotting.validation_figure(val), d / "fig6.png"),
    }
    obj = summary_json(model, ident, val) | {"identified_model": ident.to_json()}
    files["model"] = write_json_atomic(d / "identified.json", obj)
    return {k: str(v) for k, v in files.items()}


def write_authority(auth, out_dir: str | Path) -> dict[str, str]:
    """Write ``authority.png`` and ``authority.json`` (:class:`mfi.authority.Authority`)."""
    from mfi import plotting  # lazy: start-up time

    d = claim_output(out_dir, "identify")
    fig = plotting.save(plotting.authority_figure(auth), d / "authority.png")
    obj = auth.to_json() | {"sweeps": {k: v.tolist() for k, v in auth.sweeps.items()}}
    return {"authority_figure": str(fig),
            "authority": str(write_json_atomic(d / "authority.json", obj))}
