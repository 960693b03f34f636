"""Identification of the wingbeat-averaged model: lift constant, torque maps Psi and the inverse.

Paper section 5 (eqs. 9-10) and section 6 (eqs. 11-13).  On the model of docs/spec.md the maps are
identified by simulation, at rest and at the hover frequency ``f0``:

* one-parameter sweeps of ``alpha_r``, ``alpha_l``, ``gamma`` over ``[-1, 1]`` and random
  combinations of all three;
* the paper's fit (eq. 9): ``tau_yaw = a11 alpha_r + a12 alpha_l``, ``tau_pitch = a21 alpha_r +
  a22 alpha_l``, ``tau_roll = c gamma^3``, each with R^2 and the largest residual ``delta``
  over all samples (sweeps and random combinations);
* the roll map as it really is: a table of ``tau_roll(gamma)``, its monotone branches and an
  inverse on them (:class:`InverseMap`), since on the "paper" parameterisation it is neither cubic
  nor monotonic (erratum E6);
* the lift maximum over the nominal rotation amplitude (:func:`find_lift_maximum`), the
  ``Upsilon_0`` of the ``paper-liftmax`` family.

Torque axes: roll = ``tau_x``, pitch = ``tau_y``, yaw = ``tau_z`` (body frame).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace

import numpy as np

from mfi.averaging import lift_fit, mean_wrench, mean_wrench_batch
from mfi.errors import MfiInputError
from mfi.model import Model

__all__ = ["TorqueMap", "IdentifiedModel", "InverseMap", "identify", "sweep_grid",
           "RHO_FREQUENCY", "LiftMaximum", "find_lift_maximum"]

#: Relative frequency authority ``rho`` of eq. 13 (docs/spec.md section 4).
RHO_FREQUENCY = 0.1
#: Points of the fine roll table used by the inverse map.
ROLL_TABLE_POINTS = 161

Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class TorqueMap:
    """Paper eq. 9 fitted coefficients [N m] with fit quality.

    ``r2`` and ``delta_max_Nm`` are dicts over ``"roll", "pitch", "yaw"``.
    """

    a11: float
    a12: float
    a21: float
    a22: float
    c: float
    r2: dict
    delta_max_Nm: dict

    def predict(self, params: np.ndarray) -> np.ndarray:
        """Torques ``(roll, pitch, yaw)`` (..., 3) of eq. 9 for parameters (..., >=3)."""
        p = np.asarray(params, dtype=float)
        ar, al, g = p[..., 0], p[..., 1], p[..., 2]
        return np.stack([self.c * g ** 3, self.a21 * ar + self.a22 * al,
                         self.a11 * ar + self.a12 * al], -1)


@dataclass(frozen=True)
class IdentifiedModel:
    """The identified wingbeat-averaged model (what ``mfi identify`` writes as JSON).

    Attributes
    ----------
    key : str
        Cache key (model and code version).
    roll_parameterization : str
    f0_hz : float
        Hover frequency [Hz].
    lift_constant : float
        ``a`` of ``F_z = a f^2`` [N/Hz^2].
    lift_max_relative_residual : float
    torque_map : TorqueMap
    roll_table : array, shape (ROLL_TABLE_POINTS, 2)
        ``(gamma, tau_roll [N m])`` at rest, ``f0``, ``alpha = 0``.
    coupling : dict
        The coupling eq. 9 neglects, in N m (and the relative lift change).
    sweeps : dict
        ``name -> (K, 10)`` rows ``alpha_r, alpha_l, gamma, f, f_b (3), tau_b (3)`` of the
        one-parameter sweeps, the random combinations (``"random"``) and the alpha sweeps at
        ``gamma = -1, +1`` (``"alpha_r_gamma_m1"`` ...).
    """

    key: str
    roll_parameterization: str
    f0_hz: float
    lift_constant: float
    lift_max_relative_residual: float
    torque_map: TorqueMap
    roll_table: np.ndarray
    coupling: dict
    sweeps: dict

    def inverse(self, rho: float = RHO_FREQUENCY) -> InverseMap:
        return InverseMap.from_identified(self, rho)

    def to_json(self) -> dict:
        d = asdict(self)
        d["roll_table"] = self.roll_table.tolist()
        d["sweeps"] = {k: np.asarray(v).tolist() for k, v in self.sweeps.items()}
        return d

    @classmethod
    def from_json(cls, d: dict) -> IdentifiedModel:
        d = dict(d)
        d["torque_map"] = TorqueMap(**d["torque_map"])
        d["roll_table"] = np.asarray(d["roll_table"], dtype=float)
        d["sweeps"] = {k: np.asarray(v, dtype=float) for k, v in d["sweeps"].items()}
        return cls(**d)

    def roll_samples(self, step: float = 0.1) -> list[list[float]]:
        """``[[gamma, tau_roll], ...]`` at ``gamma = -1, -1 + step, ..., 1``."""
        g = np.round(np.arange(-1.0, 1.0 + step / 2, step), 10) + 0.0  # no -0.0
        tau = np.interp(g, self.roll_table[:, 0], self.roll_table[:, 1])
        return [[float(a), float(b)] for a, b in zip(g, tau, strict=True)]


def _monotone_branch(g: np.ndarray, tau: np.ndarray) -> tuple[int, int]:
    """Index range ``[i0, i1]`` of the longest strictly monotone run that ends at ``g[-1]``."""
    d = np.sign(np.diff(tau))
    i = len(d) - 1
    while i > 0 and d[i - 1] == d[-1] and d[i - 1] != 0:
        i -= 1
    return i, len(g) - 1


@dataclass(frozen=True)
class InverseMap:
    """``Psi_hat^{-1}`` of eq. 10 with saturation, and the frequency map of eq. 13.

    Pitch and yaw: the 2x2 linear map of eq. 9 inverted, then saturated to ``[-1, 1]``.
    Roll: the tabulated map inverted on its monotone branches: a desired torque of the sign that
    ``gamma = +1`` produces is sought on the branch ending at ``+1``, the other sign on the branch
    ending at ``-1``; beyond a branch's range the parameter saturates at its end.

    Attributes
    ----------
    B : array (2, 2)
        ``[[alpha_r], [alpha_l]] = B @ [[tau_pitch], [tau_yaw]]``.
    pos_gamma, pos_tau, neg_gamma, neg_tau : arrays
        The two monotone roll branches, sorted by torque.
    pos_sign : float
        Sign of the roll torque at ``gamma = +1``.
    f0_hz, rho : float
        Hover frequency and frequency authority of eq. 13.
    """

    B: np.ndarray
    pos_gamma: np.ndarray
    pos_tau: np.ndarray
    neg_gamma: np.ndarray
    neg_tau: np.ndarray
    pos_sign: float
    f0_hz: float
    rho: float

    @classmethod
    def from_identified(cls, ident: IdentifiedModel, rho: float = RHO_FREQUENCY) -> InverseMap:
        tm = ident.torque_map
        A = np.array([[tm.a21, tm.a22], [tm.a11, tm.a12]])  # (pitch, yaw) from (alpha_r, alpha_l)
        g, tau = ident.roll_table[:, 0], ident.roll_table[:, 1]
        half = len(g) // 2
        i0, i1 = _monotone_branch(g[half:], tau[half:])
        pg, pt = g[half:][i0:i1 + 1], tau[half:][i0:i1 + 1]
        j0, j1 = _monotone_branch(-g[:half + 1][::-1], tau[:half + 1][::-1])
        ng, nt = g[:half + 1][::-1][j0:j1 + 1], tau[:half + 1][::-1][j0:j1 + 1]
        po, no = np.argsort(pt), np.argsort(nt)
        return cls(B=np.linalg.inv(A), pos_gamma=pg[po], pos_tau=pt[po], neg_gamma=ng[no],
                   neg_tau=nt[no], pos_sign=1.0 if tau[-1] >= 0 else -1.0, f0_hz=ident.f0_hz,
                   rho=rho)

    def gamma(self, tau_roll: float) -> float:
        """Roll parameter for a desired mean roll torque [N m], saturated."""
        use_pos = (tau_roll >= 0) == (self.pos_sign > 0)
        tg, tt = (self.pos_gamma, self.pos_tau) if use_pos else (self.neg_gamma, self.neg_tau)
        return float(np.interp(tau_roll, tt, tg))

    def alphas(self, tau_pitch: float, tau_yaw: float) -> tuple[float, float]:
        """``(alpha_r, alpha_l)`` for desired pitch and yaw torques [N m], each saturated."""
        a = self.B @ np.array([tau_pitch, tau_yaw])
        return float(np.clip(a[0], -1, 1)), float(np.clip(a[1], -1, 1))

    def frequency(self, u_z: float) -> float:
        """Eq. 13: ``f = f0 (1 + rho sat(u_z))`` [Hz]."""
        return self.f0_hz * (1.0 + self.rho * float(np.clip(u_z, -1.0, 1.0)))

    def params(self, tau_roll: float, tau_pitch: float, tau_yaw: float, u_z: float) -> np.ndarray:
        """Wing parameters ``(alpha_r, alpha_l, gamma, f)`` for desired torques and ``u_z``."""
        ar, al = self.alphas(tau_pitch, tau_yaw)
        return np.array([ar, al, self.gamma(tau_roll), self.frequency(u_z)])


def sweep_grid(n_sweep: int = 21, n_random: int = 200, seed: int = 0) -> dict[str, np.ndarray]:
    """Parameter sets ``(alpha_r, alpha_l, gamma)`` of the identification, shape (K, 3) each."""
    g = np.linspace(-1.0, 1.0, n_sweep)
    out = {}
    for k, name in enumerate(("alpha_r", "alpha_l", "gamma")):
        p = np.zeros((n_sweep, 3))
        p[:, k] = g
        out[name] = p
    out["random"] = np.random.default_rng(seed).uniform(-1.0, 1.0, (n_random, 3))
    return out


def _r2(y: np.ndarray, yhat: np.ndarray) -> float:
    ss = float(np.sum((y - y.mean()) ** 2))
    return 1.0 - float(np.sum((y - yhat) ** 2)) / ss if ss > 0 else math.nan


def _batched(model: Model, P: np.ndarray, progress: Progress | None, chunk: int = 64):
    out = np.empty((len(P), 6))
    for i in range(0, len(P), chunk):
        out[i:i + chunk] = mean_wrench_batch(model, P[i:i + chunk])
        if progress is not None:
            progress(min(i + chunk, len(P)), len(P))
    return out


def identify(model: Model, n_sweep: int = 21, n_random: int = 200, seed: int = 0,
             progress: Progress | None = None, key: str = "") -> IdentifiedModel:
    """Identify the wingbeat-averaged model of ``model`` at rest and at ``f0``.

    Parameters
    ----------
    n_sweep : int
        Points of each one-parameter sweep (at least 21).
    n_random : int
        Random parameter combinations.
    seed : int
        Seed of the random combinations.
    progress : callable, optional
        ``progress(done, total)`` after each chunk of mean-wrench evaluations.
    """
    fit = lift_fit(model)
    rows, roll_table = _sample(model, fit.f0_hz, n_sweep, n_random, seed, progress)
    tm, at_gamma = _fit_torque_map(rows)
    coupling = _coupling(rows, roll_table, model.mass * model.g) | {
        "alpha_coefficients_at": at_gamma}
    return IdentifiedModel(
        key=key, roll_parameterization=model.roll_parameterization, f0_hz=fit.f0_hz,
        lift_constant=fit.a, lift_max_relative_residual=fit.max_relative_residual,
        torque_map=tm, roll_table=roll_table, coupling=coupling, sweeps=rows)


def _sample(model: Model, f0: float, n_sweep: int, n_random: int, seed: int,
            progress: Progress | None) -> tuple[dict, np.ndarray]:
    """Mean wrench rows ``(params (4), f_b (3), tau_b (3))`` of every sweep, and the roll table."""
    grids = sweep_grid(n_sweep, n_random, seed)
    roll_g = np.linspace(-1.0, 1.0, ROLL_TABLE_POINTS)
    # the alpha sweeps repeated at gamma = -1 and +1 show how the wing's rotation amplitude
    # changes the pitch and yaw authority (a coupling eq. 9 neglects)
    for gname, gval in (("m1", -1.0), ("p1", 1.0)):
        for k in ("alpha_r", "alpha_l"):
            grids[f"{k}_gamma_{gname}"] = grids[k] + np.array([0.0, 0.0, gval])
    names = list(grids)
    blocks = [grids[n] for n in names] + [np.column_stack([0 * roll_g, 0 * roll_g, roll_g])]
    P3 = np.concatenate(blocks)
    P = np.column_stack([P3, np.full(len(P3), f0)])
    W = _batched(model, P, progress)
    rows, i = {}, 0
    for name, b in zip(names + ["roll_table"], blocks, strict=True):
        rows[name] = np.column_stack([P[i:i + len(b)], W[i:i + len(b)]])
        i += len(b)
    return rows, rows.pop("roll_table")[:, [2, 7]]


def _slope(x: np.ndarray, y: np.ndarray) -> float:
    """Least-squares slope of ``y = s x`` through the origin."""
    return float(np.dot(x, y) / np.dot(x, x))


def _fit_torque_map(rows: dict) -> tuple[TorqueMap, dict]:
    """Eq. 9 fitted on the sweeps, with R^2 and residuals; the alpha slopes at gamma = -1, +1."""
    def col(name, j):
        return rows[name][:, j]

    a11, a12 = _slope(col("alpha_r", 0), col("alpha_r", 9)), _slope(col("alpha_l", 1),
                                                                     col("alpha_l", 9))
    a21, a22 = _slope(col("alpha_r", 0), col("alpha_r", 8)), _slope(col("alpha_l", 1),
                                                                     col("alpha_l", 8))
    c = _slope(col("gamma", 2) ** 3, col("gamma", 7))
    at_gamma = {}
    for gname in ("m1", "p1"):
        r, l = f"alpha_r_gamma_{gname}", f"alpha_l_gamma_{gname}"
        at_gamma[f"gamma_{'+' if gname == 'p1' else '-'}1"] = {
            "a11": _slope(col(r, 0), col(r, 9) - col(r, 9).mean()),
            "a12": _slope(col(l, 1), col(l, 9) - col(l, 9).mean()),
            "a21": _slope(col(r, 0), col(r, 8) - col(r, 8).mean()),
            "a22": _slope(col(l, 1), col(l, 8) - col(l, 8).mean())}
    allrows = np.concatenate([rows[k] for k in ("alpha_r", "alpha_l", "gamma", "random")])
    pred = TorqueMap(a11, a12, a21, a22, c, {}, {}).predict(allrows[:, :3])
    sim = allrows[:, 7:10]
    axes = ("roll", "pitch", "yaw")
    r2 = {a: _r2(sim[:, k], pred[:, k]) for k, a in enumerate(axes)}
    dmax = {a: float(np.max(np.abs(sim[:, k] - pred[:, k]))) for k, a in enumerate(axes)}
    return TorqueMap(a11, a12, a21, a22, c, r2, dmax), at_gamma


def _coupling(rows: dict, roll_table: np.ndarray, weight_N: float) -> dict:
    """What eq. 9 neglects: cross-axis torques, lift changes, the shape of the roll map."""
    allrows = np.concatenate([rows[k] for k in ("alpha_r", "alpha_l", "gamma", "random")])
    tau = roll_table[:, 1]
    return {
        "roll_from_alpha_max_Nm": float(max(np.abs(rows["alpha_r"][:, 7]).max(),
                                            np.abs(rows["alpha_l"][:, 7]).max())),
        "pitch_yaw_from_gamma_max_Nm": float(np.abs(rows["gamma"][:, 8:10]).max()),
        "lift_relative_change_max": float(np.abs(allrows[:, 6] / weight_N - 1.0).max()),
        "roll_map_monotonic": bool(np.all(np.diff(tau) > 0) or np.all(np.diff(tau) < 0)),
        "roll_map_sign_changes_on_positive_gamma": int(np.sum(np.diff(np.sign(
            tau[roll_table[:, 0] > 0])) != 0)),
    }


@dataclass(frozen=True)
class LiftMaximum:
    """The nominal rotation amplitude of largest mean lift (the ``paper-liftmax`` family).

    Attributes
    ----------
    upsilon_rad : float
        ``Upsilon*`` [rad], the maximiser of the mean lift at rest of the symmetric eq. 8
        wingbeat (``alpha = gamma = 0``) over the rotation amplitude.
    f_hz : float
        Frequency of the evaluation [Hz]: ``f0`` of eq. 8 at the preset's amplitude.  At rest
        every force term scales as ``f^2``, so the maximiser does not depend on it.
    lift_over_weight : float
        Mean lift at ``Upsilon*`` and ``f_hz`` over the weight [1].
    lift_over_weight_preset : float
        The same at the preset's amplitude (1 up to the lift fit's residual).
    samples : array, shape (K, 2)
        The coarse grid ``(Upsilon [rad], lift / weight)`` that bracketed the maximum.
    """

    upsilon_rad: float
    f_hz: float
    lift_over_weight: float
    lift_over_weight_preset: float
    samples: np.ndarray

    def to_json(self) -> dict:
        return asdict(self) | {"samples": self.samples.tolist()}

    @classmethod
    def from_json(cls, d: dict) -> LiftMaximum:
        return cls(**(dict(d) | {"samples": np.asarray(d["samples"], dtype=float)}))


def _with_amplitude(model: Model, upsilon_rad: float) -> Model:
    """``model`` on the ``paper`` kinematics with the preset's rotation amplitude replaced."""

    p = model.preset
    return replace(model, kinematics="paper",
                   preset=replace(p, wing=replace(p.wing, rotation_amplitude=float(upsilon_rad))))


def find_lift_maximum(model: Model, lo_rad: float = math.radians(20.0),
                      hi_rad: float = math.radians(80.0), n_grid: int = 25,
                      xatol_rad: float = 1e-7) -> LiftMaximum:
    """The rotation amplitude ``Upsilon*`` of largest mean lift of eq. 8 at ``alpha = gamma = 0``.

    A 1-D maximisation: the lift at rest at ``f0`` on a grid of ``n_grid`` amplitudes in
    ``[lo_rad, hi_rad]``, then bounded Brent search between the neighbours of the best grid
    point (to ``xatol_rad``).  Only the preset, the force switches and the numerics of
    ``model`` matter (its kinematics are replaced by eq. 8).
    """
    from scipy.optimize import minimize_scalar  # lazy: start-up time


    base = _with_amplitude(model, model.preset.wing.rotation_amplitude)
    f0 = lift_fit(base).f0_hz
    weight = model.mass * model.g

    def lift(ups: float) -> float:
        return float(mean_wrench(_with_amplitude(model, ups), [0.0, 0.0, 0.0, f0])[2]) / weight

    grid = np.linspace(lo_rad, hi_rad, n_grid)
    L = np.array([lift(u) for u in grid])
    i = int(np.argmax(L))
    if i in (0, n_grid - 1):
        raise MfiInputError(f"the mean lift has no maximum between {math.degrees(lo_rad):g} "
                            f"and {math.degrees(hi_rad):g} deg of rotation amplitude for preset "
                            f"{model.preset.name!r}; the paper-liftmax kinematics need one")
    res = minimize_scalar(lambda u: -lift(u), bounds=(grid[i - 1], grid[i + 1]),
                          method="bounded", options={"xatol": xatol_rad})
    return LiftMaximum(upsilon_rad=float(res.x), f_hz=f0, lift_over_weight=-float(res.fun),
                       lift_over_weight_preset=lift(model.preset.wing.rotation_amplitude),
                       samples=np.column_stack([grid, L]))
