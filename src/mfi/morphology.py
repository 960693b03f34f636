"""Morphology and environment of the insect: frozen dataclasses loaded from TOML presets.

A preset is a TOML file (see ``mfi/presets/mfi.toml``) in which every quantity is a table
``{value, unit, source}``.  The unit must be the SI unit this module expects; the source is kept
so that reports can say where each number came from; it is required (write
``source = "assumed"`` when unknown).  Derived quantities (inertia of the ellipsoidal body,
maximum chord, hinge of each wing) are properties, not stored fields.
:func:`plausibility_warnings` flags values outside the range of insects and insect-scale robots.

An optional section ``[measured]`` records the measured hover of the flyer the preset describes
(wingbeat frequency, and optionally stroke amplitude and mid-stroke angle of attack); it is
parsed into :class:`Measured` on :attr:`Preset.measured` and used by ``mfi validate``
(:mod:`mfi.experiments.validate`).  It is provenance, not physics: it does not change the model.

An optional table ``[kinematics.fourier]`` gives the Fourier coefficients of the ``fourier``
kinematics family (``docs/kinematics.md``): keys ``stroke_cos``, ``stroke_sin``,
``deviation_cos``, ``deviation_sin``, ``rotation_cos``, ``rotation_sin``, each ``{value = [...],
unit = "rad", source = "..."}``; parsed into :attr:`Preset.fourier`, which a ``fourier`` model
given no coefficients of its own flies.

References
----------
``docs/spec.md`` sections 1 (frames, air and gravity), 2 (wings) and 5 (the reference preset).
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import MISSING, dataclass, field, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from mfi.errors import MfiInputError

__all__ = ["Body", "Wing", "Environment", "Measured", "Preset", "load_preset", "preset_names",
           "plausibility_warnings", "PLAUSIBLE_RANGES", "hover_problems", "no_hover_orbit",
           "tip_speed_mps",
           "WINGBEAT_RANGE_HZ", "SPEED_OF_SOUND_MPS", "MAX_TIP_MACH", "HOVER_FIELDS"]


def _q(unit: str, shape: int | None = None, positive: bool = True, default: Any = None,
       default_source: str = "") -> Any:
    """Field metadata: SI unit, expected vector length (None for scalars), positivity.

    A field with a ``default`` may be left out of a preset file; it then takes the default and
    ``default_source`` as its source.
    """
    meta = {"unit": unit, "shape": shape, "positive": positive, "default_source": default_source}
    if default is None:
        return field(metadata=meta)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class Body:
    """Rigid body of the insect (wings are massless, paper sections 2-3).

    Attributes
    ----------
    mass : float
        Mass ``m`` [kg].
    semi_axes : tuple of 3 float
        Semi-axes ``(a, b, c)`` of the solid ellipsoid along ``(x_b, y_b, z_b)`` [m].
    """

    mass: float = _q("kg")
    semi_axes: tuple[float, float, float] = _q("m", 3)

    @property
    def inertia(self) -> np.ndarray:
        """Principal inertia ``(Ixx, Iyy, Izz)`` about the centre of mass [kg m^2], shape (3,)."""
        a, b, c = self.semi_axes
        return self.mass / 5.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])


@dataclass(frozen=True)
class Wing:
    """One wing of the pair; the right wing is the mirror image of the left in ``y_b``.

    Attributes
    ----------
    length : float
        Wing length ``R`` from hinge to tip [m].
    mean_chord : float
        Mean chord ``c_bar`` of the elliptic planform [m].
    rotation_axis_chord_fraction : float
        Position ``x0_hat`` of the rotation axis behind the leading edge, fraction of chord [1].
    hinge : tuple of 3 float
        Hinge of the left wing ``(x_h, d_h, z_h)`` in B [m]; the right wing has ``-d_h``.
    stroke_amplitude : float
        Stroke amplitude ``Phi`` of both wings [rad].
    rotation_amplitude : float
        Rotation amplitude ``Upsilon`` of both wings at zero control input [rad]; the angle of
        attack at mid-stroke is ``pi/2 - Upsilon``.  Optional in a preset file: ``pi/4``
        (paper eq. 8) if left out.
    """

    length: float = _q("m")
    mean_chord: float = _q("m")
    rotation_axis_chord_fraction: float = _q("1")
    hinge: tuple[float, float, float] = _q("m", 3, positive=False)
    stroke_amplitude: float = _q("rad")
    rotation_amplitude: float = _q("rad", default=math.pi / 4,
                                   default_source="pi/4, paper eq. 8 (Upsilon at gamma = 0)")

    @property
    def max_chord(self) -> float:
        """Root-to-tip maximum chord ``c_max = 4 c_bar / pi`` of the elliptic planform [m]."""
        return 4.0 * self.mean_chord / math.pi

    @property
    def area(self) -> float:
        """Planform area of one wing ``R c_bar`` [m^2]."""
        return self.length * self.mean_chord


@dataclass(frozen=True)
class Environment:
    """Air and gravity.

    Attributes
    ----------
    rho_air : float
        Air density [kg/m^3].
    g : float
        Gravitational acceleration [m/s^2].
    """

    rho_air: float = _q("kg/m^3")
    g: float = _q("m/s^2")


@dataclass(frozen=True)
class Measured:
    """The measured hover of the flyer a preset describes (section ``[measured]``).

    Attributes
    ----------
    frequency : float
        Wingbeat frequency in hover [Hz].
    stroke_amplitude : float or None
        Stroke amplitude ``Phi`` [rad]: HALF the peak-to-peak stroke angle, as in the model's
        ``phi = Phi cos(omega t)``; None if not measured.
    angle_of_attack : float or None
        Geometric angle of attack at mid-stroke [rad]; the model's is
        ``pi/2 - wing.rotation_amplitude``.  None if not measured.
    """

    frequency: float = field(metadata={"unit": "Hz", "shape": None, "positive": True})
    stroke_amplitude: float | None = field(
        default=None, metadata={"unit": "rad", "shape": None, "positive": True, "max": math.pi})
    angle_of_attack: float | None = field(
        default=None, metadata={"unit": "rad", "shape": None, "positive": True,
                                "max": math.pi / 2})


@dataclass(frozen=True)
class Preset:
    """A complete model: body, wings and environment, with provenance.

    Attributes
    ----------
    name : str
        Preset name (the file stem for files given by path).
    description : str
        One-line description.
    body, wing, environment
        The parts.
    measured : Measured or None
        The measured hover of the flyer (section ``[measured]``), None if the file has none.
        Provenance like ``sources``: it takes no part in equality and hashing (two presets
        with the same physics share cached results).
    sources : dict
        ``"section.field" -> source`` for every quantity of the file (``"measured.frequency"``
        and so on included).
    path : str
        File the preset was loaded from.
    fourier : FourierKinematics or None
        Coefficients of the ``fourier`` kinematics family (table ``[kinematics.fourier]``), None
        if the file has none.
    """

    name: str
    description: str
    body: Body
    wing: Wing
    environment: Environment
    measured: Measured | None = field(default=None, compare=False)
    sources: dict[str, str] = field(default_factory=dict, compare=False, hash=False)
    path: str = field(default="", compare=False)
    fourier: Any = None

    def summary(self) -> dict[str, Any]:
        """The preset's parameters as the JSON object ``preset_parameters`` of the CLI."""
        w = self.wing
        return {
            "mass_kg": self.body.mass,
            "wing_length_m": w.length,
            "mean_chord_m": w.mean_chord,
            "rotation_axis_chord_fraction": w.rotation_axis_chord_fraction,
            "hinge_m": list(w.hinge),
            "inertia_kgm2": [float(x) for x in self.body.inertia],
            "stroke_amplitude_rad": w.stroke_amplitude,
            "rho_air_kgm3": self.environment.rho_air,
            "g_mps2": self.environment.g,
        }

    def with_changes(self, **parts: Any) -> Preset:
        """A copy with whole parts replaced, e.g. ``preset.with_changes(body=Body(...))``."""

        return replace(self, **parts)


_SECTIONS = {"body": Body, "wing": Wing, "environment": Environment}
#: Optional sections: parsed only when present in the file.
_OPTIONAL_SECTIONS = {"measured": Measured}


def preset_names() -> list[str]:
    """Names of the presets shipped with the package."""
    files = resources.files("mfi.presets")
    return sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".toml"))


def _is_path(s: str) -> bool:
    """A preset argument is a path if it has a path separator or ends in ``.toml``."""
    seps = {"/", os.sep} | ({os.altsep} if os.altsep else set())
    return s.endswith(".toml") or any(sep in s for sep in seps)


def _resolve(name_or_path: str | Path) -> Path:
    s = str(name_or_path)
    if isinstance(name_or_path, Path) or _is_path(s):
        p = Path(s)
        if p.is_dir():
            raise MfiInputError(f"preset path {s!r} is a directory, not a TOML file; give the "
                                f"path of a .toml file or one of the names {preset_names()}")
        if not p.is_file():
            raise MfiInputError(f"preset file {s!r} does not exist; give a path to a TOML file "
                                f"or one of the names {preset_names()}")
        return p
    if s not in preset_names():
        hint = f" (for the file {s!r} here, write ./{s})" if Path(s).is_file() else ""
        raise MfiInputError(f"unknown preset {s!r}; use one of {preset_names()} or a path to a "
                            f"TOML file{hint}")
    return Path(str(resources.files("mfi.presets") / f"{s}.toml"))


def _value(sec: str, key: str, entry: Any, meta: dict, where: str) -> Any:
    name = f"{sec}.{key}"
    if not isinstance(entry, dict) or "value" not in entry or "unit" not in entry:
        raise MfiInputError(f"{where}: {name} must be a table {{value = ..., unit = "
                            f"\"{meta['unit']}\", source = \"...\"}}")
    extra = set(entry) - {"value", "unit", "source"}
    if extra:
        raise MfiInputError(f"{where}: {name} has unknown key(s) {sorted(extra)}; allowed are "
                            "value, unit, source")
    src = entry.get("source")
    if not isinstance(src, str) or not src.strip():
        raise MfiInputError(f"{where}: {name} has no source; add source = \"...\" saying where "
                            "the value comes from, or source = \"assumed\" if unknown")
    if entry["unit"] != meta["unit"]:
        raise MfiInputError(f"{where}: {name} has unit {entry['unit']!r}; give it in "
                            f"{meta['unit']!r}")
    v = entry["value"]
    shape = meta["shape"]
    items = v if shape else [v]
    if shape and (not isinstance(v, list) or len(v) != shape):
        raise MfiInputError(f"{where}: {name} must be a list of {shape} numbers")
    for x in items:
        if isinstance(x, bool) or not isinstance(x, int | float):
            raise MfiInputError(f"{where}: {name} must be a number, not {x!r}")
        if not math.isfinite(x):
            raise MfiInputError(f"{where}: {name} must be finite, not {x!r}")
        if meta["positive"] and not x > 0:
            raise MfiInputError(f"{where}: {name} must be positive, not {x!r}")
    return tuple(float(x) for x in v) if shape else float(v)


def load_preset(name_or_path: str | Path = "mfi") -> Preset:
    """Load and validate a preset by shipped name or by path to a TOML file.

    Parameters
    ----------
    name_or_path : str or Path
        ``"mfi"`` (the reference preset of ``docs/spec.md`` section 5) or a path to a TOML
        file.  An argument is a path if it contains a path separator or ends in ``.toml``,
        otherwise the name of a shipped preset (a file ``mfi`` in the current directory is
        loaded as ``./mfi``); a ``Path`` object is always a path.

    Returns
    -------
    Preset

    Raises
    ------
    MfiInputError
        One line naming the file and the field for a missing field or source, a wrong type or
        unit, a non-positive mass, length or inertia, a NaN or an unknown key.
    """
    path = _resolve(name_or_path)
    user = str(name_or_path)  # a path as the user wrote it ("./mfi", not "mfi")
    where = user if isinstance(name_or_path, Path) or _is_path(user) else str(path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError) as e:
        raise MfiInputError(f"{where}: cannot read preset ({e})") from None
    except tomllib.TOMLDecodeError as e:
        raise MfiInputError(f"{where}: not valid TOML ({e})") from None
    unknown = set(data) - {"name", "description", "kinematics", *_SECTIONS, *_OPTIONAL_SECTIONS}
    if unknown:
        raise MfiInputError(f"{where}: unknown key(s) {sorted(unknown)}; allowed are name, "
                            f"description, {', '.join([*_SECTIONS, *_OPTIONAL_SECTIONS])}, "
                            "kinematics")
    parts: dict[str, Any] = {}
    sources: dict[str, str] = {}
    for sec, cls in {**_SECTIONS, **_OPTIONAL_SECTIONS}.items():
        table = data.get(sec)
        if sec in _OPTIONAL_SECTIONS and table is None:
            parts[sec] = None
            continue
        if not isinstance(table, dict):
            if sec in _OPTIONAL_SECTIONS:
                raise MfiInputError(f"{where}: {sec} must be a section [{sec}] of tables "
                                    "{value, unit, source}")
            raise MfiInputError(f"{where}: missing section [{sec}]")
        parts[sec] = _section(sec, cls, table, sources, where)
    if parts["wing"].rotation_axis_chord_fraction >= 1.0:
        raise MfiInputError(f"{where}: wing.rotation_axis_chord_fraction must be below 1")
    _check_amplitudes(parts["wing"], where)
    name = data.get("name", path.stem)
    if not isinstance(name, str):
        raise MfiInputError(f"{where}: name must be a string")
    fourier = _kinematics_section(data["kinematics"], sources, where) \
        if "kinematics" in data else None
    return Preset(name=name, description=str(data.get("description", "")), sources=sources,
                  path=where, fourier=fourier, **parts)


def _check_amplitudes(wing: Wing, where: str) -> None:
    """Refuse wing amplitudes that no flapping wing can have (geometry, not plausibility)."""
    phi = wing.stroke_amplitude
    if phi > math.pi / 2:
        raise MfiInputError(f"{where}: wing.stroke_amplitude = {phi:g} rad exceeds pi/2 = "
                            f"{math.pi / 2:.6g} rad: at +-pi/2 both wings point along the body "
                            "axis and beyond it they pass through each other; give HALF the "
                            "peak-to-peak stroke angle, in radians")
    ups = wing.rotation_amplitude
    if ups >= math.pi / 2:
        raise MfiInputError(f"{where}: wing.rotation_amplitude = {ups:g} rad must be below "
                            f"pi/2 = {math.pi / 2:.6g} rad: the mid-stroke angle of attack is "
                            "pi/2 - rotation_amplitude, and at 0 or below the wings give no lift")


def _kinematics_section(table: Any, sources: dict[str, str], where: str) -> Any:
    """Parse ``[kinematics.fourier]`` into a :class:`mfi.kinematics.FourierKinematics`."""

    from mfi.kinematics.fourier import FourierKinematics  # lazy: start-up time

    if not isinstance(table, dict) or set(table) != {"fourier"} \
            or not isinstance(table["fourier"], dict):
        raise MfiInputError(f"{where}: kinematics must hold one table [kinematics.fourier] of "
                            "tables {value, unit, source}")
    known = [f.name for f in fields(FourierKinematics)]
    extra = set(table["fourier"]) - set(known)
    if extra:
        raise MfiInputError(f"{where}: unknown key(s) {sorted(extra)} in [kinematics.fourier]; "
                            f"allowed are {sorted(known)}")
    kwargs = {}
    for key, entry in table["fourier"].items():
        name = f"kinematics.fourier.{key}"
        if not isinstance(entry, dict) or set(entry) - {"value", "unit", "source"} \
                or "value" not in entry or entry.get("unit") != "rad":
            raise MfiInputError(f"{where}: {name} must be a table {{value = [...], unit = "
                                "\"rad\", source = \"...\"}")
        src = entry.get("source")
        if not isinstance(src, str) or not src.strip():
            raise MfiInputError(f"{where}: {name} has no source; add source = \"...\"")
        v = entry["value"]
        if not isinstance(v, list) or any(isinstance(x, bool) or not isinstance(x, int | float)
                                          for x in v):
            raise MfiInputError(f"{where}: {name} must be a list of numbers")
        kwargs[key] = v
        sources[name] = src
    try:
        return FourierKinematics(**kwargs)
    except MfiInputError as e:
        raise MfiInputError(f"{where}: {e}") from None


def _section(sec: str, cls: type, table: dict, sources: dict[str, str], where: str) -> Any:
    """Parse one section ``[sec]`` into ``cls``, recording each field's source in ``sources``."""
    known = {f.name: f for f in fields(cls)}
    extra = set(table) - set(known)
    if extra:
        raise MfiInputError(f"{where}: unknown key(s) {sorted(extra)} in [{sec}]; allowed "
                            f"are {sorted(known)}")
    kwargs = {}
    for key, f in known.items():
        if key not in table and f.default is not MISSING:
            kwargs[key] = f.default
            if f.metadata.get("default_source"):
                sources[f"{sec}.{key}"] = f.metadata["default_source"]
            continue
        if key not in table:
            raise MfiInputError(f"{where}: missing field {sec}.{key} (unit "
                                f"{f.metadata['unit']!r})")
        kwargs[key] = _value(sec, key, table[key], dict(f.metadata), where)
        sources[f"{sec}.{key}"] = table[key]["source"]
        hi = f.metadata.get("max")
        if hi is not None and kwargs[key] > hi + 1e-12:
            raise MfiInputError(f"{where}: {sec}.{key} = {kwargs[key]:g} rad exceeds "
                                f"{hi:.6g} rad; give HALF the peak-to-peak stroke angle and the "
                                "mid-stroke angle of attack, in radians")
    return cls(**kwargs)


#: ``"section.field" -> (low, high)`` in SI units: the range of insects and insect-scale robots
#: that :func:`plausibility_warnings` assumes (inclusive bounds, every vector component).
PLAUSIBLE_RANGES: dict[str, tuple[float, float]] = {
    "body.mass": (1e-7, 1e-2),
    "body.semi_axes": (2e-4, 5e-2),
    "wing.length": (1e-3, 0.1),
    "wing.mean_chord": (2e-4, 5e-2),
}


def plausibility_warnings(preset: Preset) -> list[str]:
    """One-line warnings for quantities outside the range of insects and insect-scale robots.

    The ranges (:data:`PLAUSIBLE_RANGES`) are assumptions of this package, chosen wide, not
    measured limits: a fruit fly weighs about 1 mg and a hawkmoth about 1.5-2 g, so the mass may
    lie in [0.1 mg, 10 g]; the wing length in [1 mm, 100 mm]; the body semi-axes and the mean
    chord in [0.2 mm, 50 mm].  (The chord fraction of the rotation axis must lie in (0, 1) and
    is checked by :func:`load_preset`.)  A value outside its range is still loaded and flown: a
    warning usually means a unit slip (grams given as kilograms, millimetres as metres).

    Parameters
    ----------
    preset : Preset

    Returns
    -------
    list of str
        One message per quantity out of range, naming the file, the field, the value and the
        range; empty for a plausible preset.
    """
    where = preset.path or preset.name
    return [f"{where}: {name} = {shown} {unit} lies outside {lo:g} to {hi:g} {unit}, the range "
            "assumed for insects and insect-scale robots; check the value and its unit"
            for name, shown, unit, lo, hi in _out_of_range(preset, PLAUSIBLE_RANGES)]


def _out_of_range(preset: Preset, names) -> list[tuple[str, str, str, float, float]]:
    """``(field, value as text, unit, lo, hi)`` of each field of ``names`` (keys of
    :data:`PLAUSIBLE_RANGES`) whose value, or any component of it, lies outside its range."""
    parts = {"body": preset.body, "wing": preset.wing, "environment": preset.environment}
    out = []
    for name in names:
        if name not in PLAUSIBLE_RANGES:
            continue
        lo, hi = PLAUSIBLE_RANGES[name]
        sec, key = name.split(".")
        f = next(f for f in fields(parts[sec]) if f.name == key)
        v = getattr(parts[sec], key)
        vals = v if isinstance(v, tuple) else (v,)
        if any(not lo <= x <= hi for x in vals):
            out.append((name, ", ".join(f"{x:g}" for x in vals), f.metadata["unit"], lo, hi))
    return out


#: Wingbeat frequencies of flying insects [Hz]: "from a few beats per second in large
#: butterflies to more than 1000 Hz in tiny Diptera" (W. Nachtigall, "Mechanics and
#: aerodynamics of flight", in *Insect Flight*, CRC Press, doi:10.1201/9781351073585-1,
#: abstract); the highest counts are of Forcipomyia midges, 800-950 Hz (Sotavalta 1953, as
#: summarised in Wikipedia's "Forcipomyia").  The bounds 5 and 1000 Hz are assumed from these.
#: :func:`hover_problems` refuses a preset that would hover below the range (the trim solver,
#: scaled for wingbeats of tens to hundreds of hertz, was seen to fail below about 15 Hz) and
#: warns above it.
WINGBEAT_RANGE_HZ = (5.0, 1000.0)
#: Speed of sound of the ISA sea-level atmosphere [m/s].
SPEED_OF_SOUND_MPS = 340.3
#: Highest peak wing-tip Mach number the model is valid at: its quasi-steady aerodynamics is
#: incompressible, and the usual limit of incompressible flow is Mach 0.3, where the density
#: changes by about 5 % (isentropic flow, ``d rho / rho = -M^2 dV / V``; assumed as the
#: customary bound, no single source).
MAX_TIP_MACH = 0.3
#: The fields that set the hover frequency ``f0 = sqrt(m g / a)``, ``a`` the mean lift per
#: Hz^2 of the nominal wingbeat (air density, wing size, stroke and rotation amplitudes).
HOVER_FIELDS = ("body.mass", "environment.g", "environment.rho_air", "wing.length",
                "wing.mean_chord", "wing.stroke_amplitude", "wing.rotation_amplitude")


def tip_speed_mps(preset: Preset, f_hz: float) -> float:
    """Peak wing-tip speed ``2 pi f Phi R`` [m/s] of the stroke ``phi = Phi cos(2 pi f t)``."""
    return 2.0 * math.pi * f_hz * preset.wing.stroke_amplitude * preset.wing.length


def _suspects(preset: Preset) -> str:
    """The :data:`HOVER_FIELDS` outside :data:`PLAUSIBLE_RANGES`, as text (or "")."""
    out = [f"{name} = {shown} {unit} (plausible {lo:g} to {hi:g} {unit})"
           for name, shown, unit, lo, hi in _out_of_range(preset, HOVER_FIELDS)]
    return f"; out of its plausible range: {', '.join(out)}" if out else ""


def no_hover_orbit(preset: Preset, f0_hz: float) -> str:
    """The one-line error of a preset whose periodic hover orbit the trim solver does not find
    (at a hover frequency that :func:`hover_problems` accepts), naming the fields."""
    where = preset.path or preset.name
    return (f"{where}: no hover orbit found (the trim solver does not converge) at f0 = "
            f"{f0_hz:.4g} Hz; the orbit is set by {', '.join(HOVER_FIELDS)} and "
            f"body.semi_axes{_suspects(preset)}")


def hover_problems(preset: Preset, lift_per_hz2: float) -> tuple[list[str], list[str]]:
    """Errors and warnings of the hover a preset implies, from its lift coefficient.

    Parameters
    ----------
    preset : Preset
    lift_per_hz2 : float
        ``a`` of the fit ``lift = a f^2`` of the mean vertical force of the nominal wingbeat
        at rest [N/Hz^2] (:func:`mfi.averaging.lift_fit`).

    Returns
    -------
    (list of str, list of str)
        Errors (a preset that cannot hover in the model: no lift, a hover frequency below
        :data:`WINGBEAT_RANGE_HZ`, a wing tip above :data:`MAX_TIP_MACH`) and warnings (a
        hover frequency above the insects'); one line each, naming the file, the value, the
        range, why, and the fields that set it (:data:`HOVER_FIELDS`, those out of
        :data:`PLAUSIBLE_RANGES` first).
    """
    where = preset.path or preset.name
    fields_text = ", ".join(HOVER_FIELDS)
    weight = preset.body.mass * preset.environment.g
    if not (math.isfinite(lift_per_hz2) and lift_per_hz2 > 0):
        return [f"{where}: the nominal wingbeat gives no lift (mean lift {lift_per_hz2:g} f^2 "
                f"N, f in Hz), so no hover frequency exists; it is set by {fields_text}"
                f"{_suspects(preset)}"], []
    f0 = math.sqrt(weight / lift_per_hz2)
    lo, hi = WINGBEAT_RANGE_HZ
    tip = tip_speed_mps(preset, f0)
    mach = tip / SPEED_OF_SOUND_MPS
    head = f"{where}: hover needs a wingbeat frequency f0 = {f0:.4g} Hz"
    tail = f"; f0 = sqrt(m g / a) is set by {fields_text}{_suspects(preset)}"
    errors, warnings = [], []
    if mach > MAX_TIP_MACH:
        errors.append(f"{head}, so a peak wing-tip speed of {tip:.3g} m/s, Mach {mach:.3g}, "
                      f"above Mach {MAX_TIP_MACH:g}, where the model's incompressible "
                      f"aerodynamics ends{tail}")
    elif f0 < lo:
        errors.append(f"{head}, below {lo:g} Hz, about the slowest insect wingbeat"
                      f"{tail}")
    elif f0 > hi:
        warnings.append(f"{head}, above {hi:g} Hz, about the fastest insect wingbeat "
                        f"(Forcipomyia midges); the model still holds (wing tip at Mach "
                        f"{mach:.2g}){tail}")
    return errors, warnings
