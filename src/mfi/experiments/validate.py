"""The model against measured hover: ``mfi validate``.

For a preset with a ``[measured]`` section (the hover of a real flyer: wingbeat frequency, and
where known stroke amplitude and angle of attack), the model is flown with zero control
parameters, at rest, on the preset's default kinematics (the symmetric wingbeat at the preset's
stroke amplitude ``Phi`` and rotation amplitude, which the shipped presets set to the measured
ones).  Two numbers compare it with the flyer:

- the mean lift over weight at the measured frequency, ``mean_wrench(model, [0, 0, 0, f])[2] /
  (m g)``: 1 if the model predicts exactly the lift the animal needs to hover;
- the hover frequency the model predicts, ``f0 = sqrt(m g / a)`` from the lift fit ``F_z = a f^2``
  (paper eq. 11, :func:`mfi.averaging.lift_fit`), next to the measured frequency.

At rest the lift is exactly proportional to ``f^2`` (every velocity scales with ``f``), so the
two are one statement: ``lift / weight = (f_measured / f0)^2``.  Nothing is fitted or tuned to
the measurement; ``docs/validation.md`` gives the table and discusses the misses.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from mfi.averaging import lift_fit, mean_wrench
from mfi.errors import MfiInputError
from mfi.io import claim_output, write_csv_atomic, write_json_atomic
from mfi.model import Model, default_model
from mfi.morphology import Preset, load_preset, preset_names

__all__ = ["ValidationRow", "validated_preset_names", "validate_model", "validate_presets",
           "write_validation", "table_lines"]

#: CSV columns of ``validation.csv`` (one row per preset).
CSV_COLUMNS = ("preset", "mass_kg", "weight_N", "measured_frequency_hz", "lift_N",
               "lift_over_weight", "lift_constant_N_per_Hz2", "f0_hz", "f0_over_measured",
               "stroke_amplitude_rad", "measured_stroke_amplitude_rad", "angle_of_attack_rad",
               "measured_angle_of_attack_rad", "frequency_source")

#: The quantities whose sources the report lists, ``label -> "section.field"``.
REPORTED_SOURCES = {
    "mass": "body.mass",
    "wing length": "wing.length",
    "mean chord": "wing.mean_chord",
    "stroke amplitude": "wing.stroke_amplitude",
    "angle of attack": "wing.rotation_amplitude",
    "measured frequency": "measured.frequency",
}


@dataclass(frozen=True)
class ValidationRow:
    """The model's hover prediction for one preset next to the measured hover.

    Attributes
    ----------
    preset, description : str
        Preset name and one-line description.
    mass_kg, weight_N : float
        Body mass [kg] and weight ``m g`` [N].
    measured_frequency_hz : float
        Measured hover wingbeat frequency [Hz].
    lift_N : float
        Mean vertical body force at rest, zero parameters, at the measured frequency [N].
    lift_over_weight : float
        ``lift_N / weight_N`` [1].
    lift_constant_N_per_Hz2, f0_hz : float
        Lift constant ``a`` [N/Hz^2] and predicted hover frequency ``sqrt(m g / a)`` [Hz].
    f0_over_measured : float
        ``f0_hz / measured_frequency_hz`` [1].
    stroke_amplitude_rad, angle_of_attack_rad : float
        The model's stroke amplitude ``Phi`` and mid-stroke angle of attack
        ``pi/2 - rotation_amplitude`` [rad].
    measured_stroke_amplitude_rad, measured_angle_of_attack_rad : float or None
        The measured ones, None where not measured.
    sources : dict
        ``label -> source`` of the reported quantities (:data:`REPORTED_SOURCES`).
    assumed : list of str
        ``"section.field"`` of every quantity of the preset whose source is an assumption.
    """

    preset: str
    description: str
    mass_kg: float
    weight_N: float
    measured_frequency_hz: float
    lift_N: float
    lift_over_weight: float
    lift_constant_N_per_Hz2: float
    f0_hz: float
    f0_over_measured: float
    stroke_amplitude_rad: float
    measured_stroke_amplitude_rad: float | None
    angle_of_attack_rad: float
    measured_angle_of_attack_rad: float | None
    sources: dict[str, str] = field(default_factory=dict)
    assumed: list[str] = field(default_factory=list)

    def to_json(self) -> dict:
        return asdict(self)


def validated_preset_names() -> list[str]:
    """The shipped presets that have a ``[measured]`` section."""
    return [n for n in preset_names() if load_preset(n).measured is not None]


def validate_model(model: Model) -> ValidationRow:
    """Compare ``model`` (its preset must have a ``[measured]`` section) with the measurement.

    Raises
    ------
    MfiInputError
        If the preset has no ``[measured]`` section.
    """
    p: Preset = model.preset
    meas = p.measured
    if meas is None:
        where = p.path or p.name
        raise MfiInputError(f"preset {p.name!r} ({where}) has no [measured] section; validation "
                            "needs the measured hover, e.g. [measured] frequency = { value = "
                            "230.0, unit = \"Hz\", source = \"...\" }")
    fit = lift_fit(model)
    f = meas.frequency
    weight = model.mass * model.g
    lift = float(mean_wrench(model, np.array([0.0, 0.0, 0.0, f]))[2])
    w = p.wing
    sources = {label: p.sources.get(key, "") for label, key in REPORTED_SOURCES.items()}
    assumed = sorted(k for k, v in p.sources.items() if v.strip().lower().startswith("assumed"))
    return ValidationRow(
        preset=p.name, description=p.description, mass_kg=model.mass, weight_N=weight,
        measured_frequency_hz=f, lift_N=lift, lift_over_weight=lift / weight,
        lift_constant_N_per_Hz2=fit.a, f0_hz=fit.f0_hz, f0_over_measured=fit.f0_hz / f,
        stroke_amplitude_rad=w.stroke_amplitude,
        measured_stroke_amplitude_rad=meas.stroke_amplitude,
        angle_of_attack_rad=math.pi / 2 - w.rotation_amplitude,
        measured_angle_of_attack_rad=meas.angle_of_attack, sources=sources, assumed=assumed)


def validate_presets(presets: list[str | Preset | Model] | None = None) -> list[ValidationRow]:
    """Validate the given presets (names, paths, presets or models); every shipped preset with a
    ``[measured]`` section by default."""
    items = validated_preset_names() if presets is None else presets
    return [validate_model(x if isinstance(x, Model) else default_model(x)) for x in items]


def _deg(x: float | None) -> str:
    return "-" if x is None else f"{math.degrees(x):.1f}"


def table_lines(rows: list[ValidationRow]) -> list[str]:
    """The text report: one line per preset, then the sources of each."""
    head = (f"{'preset':<12}{'mass':>9}{'Phi':>7}{'AoA':>6}{'f meas':>9}{'lift/weight':>13}"
            f"{'f0 model':>10}{'f0/f meas':>11}")
    units = f"{'':<12}{'[mg]':>9}{'[deg]':>7}{'[deg]':>6}{'[Hz]':>9}{'at f meas':>13}{'[Hz]':>10}"
    out = ["model (quasi-steady, at rest, zero parameters) against measured hover:", head, units]
    for r in rows:
        out.append(f"{r.preset:<12}{r.mass_kg * 1e6:>9.3g}{_deg(r.stroke_amplitude_rad):>7}"
                   f"{_deg(r.angle_of_attack_rad):>6}{r.measured_frequency_hz:>9.1f}"
                   f"{r.lift_over_weight:>13.3f}{r.f0_hz:>10.2f}{r.f0_over_measured:>11.3f}")
    out.append("Phi: half the peak-to-peak stroke angle; AoA: mid-stroke angle of attack "
               "(both as flown by the model)")
    for r in rows:
        out.append(f"sources of {r.preset}:")
        for label, src in r.sources.items():
            out.append(f"  {label}: {src}")
        if r.assumed:
            out.append(f"  assumed: {', '.join(r.assumed)}")
    return out


def write_validation(rows: list[ValidationRow], out_dir: str | Path) -> dict[str, str]:
    """Write ``validation.csv``, ``validation.json`` and ``validation.png`` into ``out_dir``."""
    from mfi import plotting  # lazy: start-up time

    d = claim_output(out_dir, "validate")
    csv_rows = [(r.preset, r.mass_kg, r.weight_N, r.measured_frequency_hz, r.lift_N,
                 r.lift_over_weight, r.lift_constant_N_per_Hz2, r.f0_hz, r.f0_over_measured,
                 r.stroke_amplitude_rad, r.measured_stroke_amplitude_rad, r.angle_of_attack_rad,
                 r.measured_angle_of_attack_rad, r.sources.get("measured frequency", ""))
                for r in rows]
    csv = write_csv_atomic(d / "validation.csv", CSV_COLUMNS, csv_rows)
    js = write_json_atomic(d / "validation.json", {"presets": [r.to_json() for r in rows]})
    png = plotting.save(plotting.presets_validation_figure(rows), d / "validation.png")
    return {"csv": str(csv), "json": str(js), "figure": str(png)}
