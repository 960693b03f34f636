"""3-D animation of a flight: the body, both wings at their simulated angles, the trail.

The body is the preset's ellipsoid (semi-axes along ``x_b, y_b, z_b``), posed by the state at
each frame; each wing is drawn as its planform (the elliptic chord of ``docs/spec.md`` section
2, the rotation axis at ``x0_hat`` of the chord behind the leading edge) at the stroke,
deviation and rotation angles of the kinematics family the flight flew, at the frame's time
within its wingbeat (:func:`wing_geometry`, a pure function).  The trail is the centre of mass
at the wingbeat boundaries so far; the clock gives the wingbeat (with its fraction) and the
time in milliseconds.

A frame plan (:func:`plan_frames`) shows ``frames_per_wingbeat`` frames of every ``stride``-th
wingbeat of a range.  Within a shown wingbeat the body pose comes from the recorded
within-wingbeat states (``record_within=True``) or, for a record without them (a file), from
re-flying that wingbeat from its recorded boundary state with its recorded parameters
(:func:`within_states`): in still air that reproduces the flight; in wind the air velocity
recorded at the wingbeat's start is held over the wingbeat (a gust's or turbulence's change
within one wingbeat, and raindrop impulses, are not in the files), and the small mismatch at
the wingbeat's end is spread linearly over it so that every boundary pose is the recorded one.

Each frame is drawn once (Agg, headless) and goes to every format asked for: MP4 through
matplotlib's ffmpeg writer with the ffmpeg of ``imageio-ffmpeg`` (``mfi[video]``), GIF through
Pillow from the same pixels; each file is written atomically.  This module and
:mod:`mfi.plotting` are the only ones that import matplotlib.
"""

from __future__ import annotations

import math
import os
import tempfile
from contextlib import nullcontext
from dataclasses import dataclass, replace
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib import animation
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MultipleLocator

from mfi.errors import MfiInputError
from mfi.io import _umask
from mfi.kinematics import wing_kinematics_deviation
from mfi.rotations import rotation_matrix
from mfi.slots import (
    I_CMAX,
    I_DH,
    I_R,
    I_X0,
    I_XH,
    I_ZH,
    N_STATE,
    POS,
    QUAT,
)

__all__ = ["FORMATS", "WingGeometry", "FramePlan", "wing_geometry", "plan_frames",
           "within_states", "frame_states", "FlightAnimation", "write_animation",
           "default_stride"]

#: Video formats :func:`write_animation` writes.
FORMATS = ("gif", "mp4")
_SPAN_POINTS = 25  # points along each edge of a drawn planform


@dataclass(frozen=True)
class WingGeometry:
    """Both wings at one instant, in the body frame B.

    Attributes
    ----------
    outline_b : array, shape (2, 2 * 25 + 1, 3)
        Closed planform outline of the right (0) and left (1) wing [m]: the leading edge from
        root to tip, then the trailing edge back to the root, then the first point again.
    stroke_rad, deviation_rad, rotation_rad : array, shape (2,)
        The angles ``phi, theta, vartheta`` of each wing [rad] (deviation 0 except for
        ``fourier``).
    """

    outline_b: np.ndarray
    stroke_rad: np.ndarray
    deviation_rad: np.ndarray
    rotation_rad: np.ndarray


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def wing_angles_at(t: float, params, packed) -> np.ndarray:
    """``(phi, theta, vartheta)`` [rad] of the right (row 0) and left wing at ``t`` [s] from the
    start of the wingbeat, by the kinematics functions of the packed model's family; (2, 3)."""

    u = np.asarray(params, dtype=float)
    P = np.asarray(packed, dtype=float)
    out = np.zeros((2, 3))
    for wing in (0, 1):
        a = wing_kinematics_deviation(float(t), u, P, wing)  # theta = 0 without a deviation
        out[wing] = a[0], a[3], a[6]
    return out


def wing_geometry(t: float, params, packed) -> WingGeometry:
    """The planforms of both wings at ``t`` [s] from the start of a wingbeat flown with
    ``params`` (4,) on the packed model ``packed`` (:attr:`mfi.model.Model.packed`).

    Wing ``i`` (side ``s = -1`` right, ``+1`` left) has its hinge at ``(x_h, s d_h, z_h)`` and
    the orientation ``Rz(-s phi) Rx(s theta) Ry(-vartheta)`` applied to its own span
    ``(0, s, 0)`` and leading-edge direction ``(0, 0, 1)`` (``docs/spec.md`` section 2, the
    deviation as in ``docs/kinematics.md``); the chord at radius ``r`` is
    ``c_max sqrt(1 - (2 r / R - 1)^2)``, split ``x0_hat : 1 - x0_hat`` about the rotation axis.
    """
    P = np.asarray(packed, dtype=float)
    ang = wing_angles_at(t, params, P)
    R, c_max, x0 = P[I_R], P[I_CMAX], P[I_X0]
    th = np.linspace(0.0, math.pi, _SPAN_POINTS)  # r = R (1 - cos th)/2 rounds the ends
    r = 0.5 * R * (1.0 - np.cos(th))
    c = c_max * np.sin(th)
    out = np.empty((2, 2 * _SPAN_POINTS + 1, 3))
    for wing, s in enumerate((-1.0, 1.0)):
        phi, dev, rot = ang[wing]
        M = _rz(-s * phi) @ _rx(s * dev) @ _ry(-rot)
        e_span, e_le = M @ np.array([0.0, s, 0.0]), M @ np.array([0.0, 0.0, 1.0])
        hinge = np.array([P[I_XH], s * P[I_DH], P[I_ZH]])
        axis = hinge + r[:, None] * e_span
        le = axis + (x0 * c)[:, None] * e_le
        te = axis - ((1.0 - x0) * c)[:, None] * e_le
        out[wing] = np.concatenate([le, te[::-1], le[:1]])
    return WingGeometry(outline_b=out, stroke_rad=ang[:, 0].copy(),
                        deviation_rad=ang[:, 1].copy(), rotation_rad=ang[:, 2].copy())


@dataclass(frozen=True)
class FramePlan:
    """Which instant each frame shows.

    Attributes
    ----------
    wingbeat : array of int, shape (F,)
        The wingbeat ``k`` each frame lies in.
    phase : array, shape (F,)
        Fraction of that wingbeat elapsed, in [0, 1).
    t_s : array, shape (F,)
        Time of the frame [s].
    frames_per_wingbeat, stride : int
    """

    wingbeat: np.ndarray
    phase: np.ndarray
    t_s: np.ndarray
    frames_per_wingbeat: int
    stride: int

    def __len__(self) -> int:
        return len(self.wingbeat)


def default_stride(n_wingbeats: int, frames_per_wingbeat: int, max_frames: int = 240) -> int:
    """The smallest stride that keeps ``n_wingbeats`` shown wingbeats within ``max_frames``."""
    return max(1, math.ceil(n_wingbeats * frames_per_wingbeat / max_frames))


def plan_frames(rec, frames_per_wingbeat: int = 8, start: int = 0, stop: int | None = None,
                stride: int | None = None) -> FramePlan:
    """Frames of every ``stride``-th wingbeat of ``start..stop-1`` (all completed wingbeats by
    default; :func:`default_stride` by default), ``frames_per_wingbeat`` per wingbeat."""
    K = rec.wingbeats
    stop = K if stop is None else stop
    if frames_per_wingbeat < 1:
        raise MfiInputError(f"--frames-per-wingbeat must be at least 1, got "
                            f"{frames_per_wingbeat}")
    if K == 0:
        raise MfiInputError("the flight completed no wingbeat: nothing to animate")
    if not (0 <= start < stop <= K):
        raise MfiInputError(f"--wingbeats START:STOP must satisfy 0 <= START < STOP <= {K} (the "
                            f"flight's completed wingbeats), got {start}:{stop}")
    if stride is None:
        stride = default_stride(len(range(start, stop)), frames_per_wingbeat)
    if stride < 1:
        raise MfiInputError(f"--stride must be at least 1, got {stride}")
    ks = np.repeat(np.arange(start, stop, stride), frames_per_wingbeat)
    ph = np.tile(np.arange(frames_per_wingbeat) / frames_per_wingbeat, len(ks) //
                 frames_per_wingbeat)
    t = rec.t_s[ks] + ph / rec.params[ks, 3]
    return FramePlan(wingbeat=ks, phase=ph, t_s=t, frames_per_wingbeat=frames_per_wingbeat,
                     stride=stride)


def within_states(rec, model, k: int, wind_w: np.ndarray | None = None) -> np.ndarray:
    """States (n + 1, 13) at the RK4 step boundaries of wingbeat ``k`` of ``rec``.

    The recorded ones if ``rec`` has them; else wingbeat ``k`` re-flown from its boundary state
    with its parameters (module docstring: in wind, the air velocity ``wind_w[k]`` held over the
    wingbeat, and the end mismatch spread linearly over it).
    """
    from mfi.sim import simulate  # lazy: start-up time

    if rec.states_fine is not None:
        return rec.states_fine[k]
    m = model
    if wind_w is not None and np.any(wind_w[k] != 0):
        m = replace(model, wind_w=tuple(np.add(model.wind_w, wind_w[k]).tolist()))
    fine = simulate(m, rec.states[k], schedule=rec.params[k:k + 1], record_within=True)
    if fine.wingbeats != 1:  # left the envelope when re-flown: hold the boundary pose
        return np.repeat(rec.states[k][None], model.numerics.steps_per_wingbeat + 1, axis=0)
    X = fine.states_fine[0].copy()
    miss = rec.states[k + 1] - X[-1]
    X += np.linspace(0.0, 1.0, len(X))[:, None] * miss[None, :]
    X[:, QUAT] /= np.linalg.norm(X[:, QUAT], axis=1, keepdims=True)
    return X


def frame_states(rec, model, plan: FramePlan, wind_w: np.ndarray | None = None) -> np.ndarray:
    """The state (F, 13) at each frame, interpolated linearly between RK4 step boundaries."""
    out = np.empty((len(plan), N_STATE))
    cache: dict[int, np.ndarray] = {}
    for i, (k, ph) in enumerate(zip(plan.wingbeat, plan.phase, strict=True)):
        if k not in cache:
            cache[int(k)] = within_states(rec, model, int(k), wind_w)
        X = cache[int(k)]
        s = ph * (len(X) - 1)
        j = min(int(s), len(X) - 2)
        w = s - j
        if w == 0.0:  # on a step boundary: the state itself
            out[i] = X[j]
        else:
            out[i] = (1.0 - w) * X[j] + w * X[j + 1]
            out[i, QUAT] /= np.linalg.norm(out[i, QUAT])
    return out


def _ordinal(n: int) -> str:
    """``2nd``, ``3rd``, ``7th``, ``11th``, ``21st``."""
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def _nice_step(x: float) -> float:
    """The smallest of 1, 2, 5 times a power of ten that is at least ``x``."""
    e = 10.0 ** math.floor(math.log10(x))
    return next(m * e for m in (1, 2, 5, 10) if m * e >= x)


def _ellipsoid_b(semi_axes, nu: int = 18, nv: int = 10) -> np.ndarray:
    """Quads (Q, 4, 3) of the body ellipsoid's surface in B [m]."""
    a, b, c = semi_axes
    u = np.linspace(0, 2 * math.pi, nu)
    v = np.linspace(0, math.pi, nv)
    pts = np.stack([a * np.outer(np.sin(v), np.cos(u)), b * np.outer(np.sin(v), np.sin(u)),
                    c * np.outer(np.cos(v), np.ones_like(u))], axis=-1)
    quads = [np.array([pts[i, j], pts[i, j + 1], pts[i + 1, j + 1], pts[i + 1, j]])
             for i in range(nv - 1) for j in range(nu - 1)]
    return np.array(quads)


class FlightAnimation:
    """A figure with the flight at frame ``i`` after :meth:`update` ``(i)``.

    Left: a close-up that follows the centre of mass (body, wings, trail), in mm of W.  Right:
    the whole flight (the trail, the hover point, the body's position and heading).

    Attributes
    ----------
    fig : matplotlib Figure
    wing_lines : list of 2 Line3D
        The wings' outlines (right, left) in the close-up, in mm of W.
    states : array (F, 13)
        The state at each frame.
    """

    def __init__(self, rec, model, plan: FramePlan, states: np.ndarray, *, title: str = "",
                 figsize=(8.0, 4.5), dpi: int = 100):
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # lazy: start-up time

        self.rec, self.model, self.plan, self.states = rec, model, plan, states
        self.packed = model.packed
        self.dpi = dpi
        self.fig = fig = Figure(figsize=figsize, dpi=dpi)
        FigureCanvasAgg(fig)  # headless, and not pyplot's: the user's backend stays
        self.ax = ax = fig.add_subplot(1, 2, 1, projection="3d")
        self.ax_all = ax_all = fig.add_subplot(1, 2, 2, projection="3d")
        fig.subplots_adjust(left=0.0, right=1.0, bottom=0.0, top=0.8, wspace=0.02)
        w = model.preset.wing
        self.half_mm = 1e3 * (w.length + abs(w.hinge[1]) + 0.3 * max(model.preset.body
                                                                        .semi_axes))
        self._quads_b = _ellipsoid_b(model.preset.body.semi_axes)
        self.body = Poly3DCollection(self._quads_b * 1e3, facecolor="#c8a06a",
                                     edgecolor="#7a5a30", linewidths=0.3, alpha=0.9)
        ax.add_collection3d(self.body)
        self.wing_fill = []
        self.wing_lines = []
        for col in ("C3", "C0"):  # right, left
            poly = Poly3DCollection([np.zeros((3, 3))], facecolor=col, alpha=0.35,
                                    edgecolor="none")
            ax.add_collection3d(poly)
            self.wing_fill.append(poly)
            (line,) = ax.plot([], [], [], color=col, lw=1.2)
            self.wing_lines.append(line)
        (self.head,) = ax.plot([], [], [], color="k", lw=1.5)
        pos_mm = rec.states[:, POS] * 1e3
        try:  # clip the trail to the close-up's box (matplotlib >= 3.10)
            (self.trail,) = ax.plot([], [], [], color="0.35", lw=1.0, axlim_clip=True)
        except (TypeError, AttributeError):
            (self.trail,) = ax.plot([], [], [], color="0.35", lw=1.0)
        # grids without numbers (text is most of a frame's cost): world-fixed lines at a
        # stated spacing, which slide through the close-up as the body moves

        lo, hi = np.minimum(pos_mm.min(axis=0), 0.0), np.maximum(pos_mm.max(axis=0), 0.0)
        mid, half = 0.5 * (lo + hi), max(0.5 * (hi - lo).max(), self.half_mm)
        for setter, c in zip((ax_all.set_xlim, ax_all.set_ylim, ax_all.set_zlim), mid,
                             strict=True):
            setter(c - 1.05 * half, c + 1.05 * half)
        grid = {ax: _nice_step(2 * self.half_mm / 4), ax_all: _nice_step(2.1 * half / 4)}
        for a, step in grid.items():
            a.set_box_aspect((1, 1, 1))
            for name in ("x", "y", "z"):
                getattr(a, f"set_{name}label")(name, fontsize=7, labelpad=-12)
                getattr(a, f"{name}axis").set_major_locator(MultipleLocator(step))
                getattr(a, f"set_{name}ticklabels")([])
        ax_all.plot(*pos_mm.T, color="0.8", lw=0.8)
        (self.trail_all,) = ax_all.plot([], [], [], color="0.2", lw=1.2)
        ax_all.plot([0], [0], [0], "+", color="C2", ms=9, mew=2)
        (self.dot,) = ax_all.plot([], [], [], "o", color="C1", ms=5)
        (self.head_all,) = ax_all.plot([], [], [], color="C1", lw=1.5)
        # titles and key as figure text: an axes legend or title costs a third of a frame
        fig.suptitle(title, fontsize=9, y=0.985)
        self.clock = fig.text(0.5, 0.855, "", ha="center", fontsize=11, family="monospace")
        fig.text(0.25, 0.805, f"close-up following the centre of mass, grid {grid[ax]:g} mm",
                 ha="center", fontsize=8)
        fig.text(0.75, 0.805, f"whole flight, grid {grid[ax_all]:g} mm", ha="center",
                 fontsize=8)
        key = (("right wing", "C3"), ("left wing", "C0"), ("x_b (head)", "k"),
               ("centre of mass", "0.35"), ("body (whole flight)", "C1"),
               ("hover point", "C2"))
        for j, (txt, col) in enumerate(key):
            fig.text(0.01, 0.03 + 0.032 * (len(key) - 1 - j), txt, color=col, fontsize=7)

    def geometry(self, i: int) -> WingGeometry:
        """The wing geometry at frame ``i`` (body frame)."""
        k = int(self.plan.wingbeat[i])
        u = self.rec.params[k]
        return wing_geometry(self.plan.phase[i] / u[3], u, self.packed)

    def wings_w_mm(self, i: int) -> np.ndarray:
        """The wing outlines (2, M, 3) at frame ``i`` in W [mm]."""
        x = self.states[i]
        R = rotation_matrix(x[QUAT])
        return 1e3 * (x[POS] + self.geometry(i).outline_b @ R.T)

    def update(self, i: int) -> None:
        """Draw frame ``i``."""
        x = self.states[i]
        R = rotation_matrix(x[QUAT])
        p_mm = 1e3 * x[POS]
        self.body.set_verts(1e3 * (x[POS] + self._quads_b @ R.T))
        for line, poly, wing in zip(self.wing_lines, self.wing_fill, self.wings_w_mm(i),
                                    strict=True):
            line.set_data_3d(*wing.T)
            poly.set_verts([wing])
        a = self.model.preset.body.semi_axes[0]
        head = np.array([p_mm, p_mm + 1e3 * 1.6 * a * R[:, 0]])
        self.head.set_data_3d(*head.T)
        k = int(self.plan.wingbeat[i])
        trail = np.vstack([self.rec.states[:k + 1, POS] * 1e3, p_mm[None]])
        self.trail.set_data_3d(*trail.T)
        self.trail_all.set_data_3d(*trail.T)
        self.dot.set_data_3d([p_mm[0]], [p_mm[1]], [p_mm[2]])
        big = np.array([p_mm, p_mm + 0.6 * self.half_mm * R[:, 0]])
        self.head_all.set_data_3d(*big.T)
        h = self.half_mm
        self.ax.set_xlim(p_mm[0] - h, p_mm[0] + h)
        self.ax.set_ylim(p_mm[1] - h, p_mm[1] + h)
        self.ax.set_zlim(p_mm[2] - h, p_mm[2] + h)
        self.clock.set_text(f"wingbeat {k + self.plan.phase[i]:7.3f}    t = "
                            f"{self.plan.t_s[i] * 1e3:8.2f} ms")

    def close(self) -> None:
        """Let go of the drawing (the figure is not pyplot's: nothing else holds it)."""
        self.fig.clear()


def _mp4_writer(fps: float):
    """matplotlib's ffmpeg writer with the ffmpeg binary of imageio-ffmpeg (``mfi[video]``)."""

    try:
        import imageio_ffmpeg  # lazy: optional dependency
    except ImportError:
        raise MfiInputError('MP4 output needs imageio-ffmpeg: pip install "mfi[video]" (or '
                            'choose --format gif)') from None
    matplotlib.rcParams["animation.ffmpeg_path"] = imageio_ffmpeg.get_ffmpeg_exe()
    return animation.FFMpegWriter(fps=fps, codec="libx264",
                                  extra_args=["-pix_fmt", "yuv420p", "-preset", "veryfast"])


def _temporary(path: Path) -> str:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.",
                               suffix=f".tmp{path.suffix}")
    os.close(fd)
    return tmp


def _save_atomic(anim: FlightAnimation, paths: dict[str, Path], fps: float,
                 progress=None) -> dict[str, str]:
    """Draw every frame once and hand it to each format; temporary files renamed at the end.

    MP4: matplotlib's ffmpeg writer draws the frame (``grab_frame``); GIF: Pillow gets the
    canvas's pixels of that same drawing (a second drawing per frame, as matplotlib's pillow
    writer would make, doubled the cost), each frame reduced
    as it comes to the first frame's 256-colour palette (the GIF format's own limit), and
    writes the GIF.  ``progress(done, total)`` is called after each frame.
    """

    from PIL import Image  # lazy: optional dependency


    tmps = {fmt: _temporary(p) for fmt, p in paths.items()}
    mp4 = _mp4_writer(fps) if "mp4" in paths else None
    frames = []
    try:
        with mp4.saving(anim.fig, tmps["mp4"], anim.dpi) if mp4 else nullcontext():
            for i in range(len(anim.plan)):
                anim.update(i)
                if mp4 is not None:
                    mp4.grab_frame()  # draws the canvas at the figure's dpi
                else:
                    anim.fig.canvas.draw()
                if "gif" in paths:
                    size = anim.fig.canvas.get_width_height()
                    rgb = Image.frombuffer("RGBA", size, bytes(anim.fig.canvas.buffer_rgba()),
                                           "raw", "RGBA", 0, 1).convert("RGB")
                    # one palette for all frames (the first frame's): unchanged pixels keep
                    # their index, so the GIF stores only what moved
                    frames.append(rgb.quantize(256) if not frames else
                                  rgb.quantize(palette=frames[0], dither=Image.Dither.NONE))
                if progress is not None:
                    progress(i + 1, len(anim.plan))
        if frames:
            frames[0].save(tmps["gif"], format="GIF", save_all=True, append_images=frames[1:],
                           duration=round(1000.0 / fps), loop=0)
        for fmt, tmp in tmps.items():
            os.chmod(tmp, 0o666 & ~_umask())
            os.replace(tmp, paths[fmt])
    except BaseException:
        for tmp in tmps.values():
            if os.path.exists(tmp):
                os.unlink(tmp)
        raise
    return {fmt: str(p) for fmt, p in paths.items()}


def write_animation(rec, model, out_path: str | Path, *, formats=("gif", "mp4"),
                    frames_per_wingbeat: int = 8, start: int = 0, stop: int | None = None,
                    stride: int | None = None, fps: float | None = None,
                    slow_motion: float | None = None, wind_w: np.ndarray | None = None,
                    title: str = "", dpi: int = 100, progress=None) -> dict:
    """Animate ``rec`` (flown on ``model``) into ``out_path`` with each suffix of ``formats``.

    ``fps`` (default 20) or ``slow_motion`` (the factor by which a shown wingbeat plays slower
    than real time: ``fps = frames_per_wingbeat * f / slow_motion``, ``f`` the mean frequency of
    the shown wingbeats) sets the frame rate; give at most one.  ``progress(done, total)``, if
    given, is called after each frame is drawn (the CLI's progress bar).

    Returns
    -------
    dict
        ``files`` (format -> path), ``frames``, ``fps``, ``slow_motion``, ``stride``,
        ``wingbeats`` (the first and last shown).
    """
    fmts = [formats] if isinstance(formats, str) else list(formats)
    bad = [f for f in fmts if f not in FORMATS]
    if bad or not fmts:
        raise MfiInputError(f"--format must be gif, mp4 or both (gif,mp4), got "
                            f"{','.join(fmts) or 'nothing'}")
    if fps is not None and slow_motion is not None:
        raise MfiInputError("give --fps or --slow-motion, not both (each sets the frame rate)")
    for name, v in (("--fps", fps), ("--slow-motion", slow_motion)):
        if v is not None and not (math.isfinite(v) and v > 0):
            raise MfiInputError(f"{name} must be a positive number, got {v}")
    plan = plan_frames(rec, frames_per_wingbeat, start, stop, stride)
    f_mean = float(np.mean(rec.params[np.unique(plan.wingbeat), 3]))
    if slow_motion is not None:
        fps = frames_per_wingbeat * f_mean / slow_motion
    fps = 20.0 if fps is None else float(fps)
    slow = frames_per_wingbeat * f_mean / fps
    states = frame_states(rec, model, plan, wind_w)
    ks = plan.wingbeat
    caption = (f"{title}\n" if title else "") + (
        f"slow motion {slow:.0f}x, {frames_per_wingbeat} frames per wingbeat, "
        + ("every wingbeat" if plan.stride == 1 else f"every {_ordinal(plan.stride)} wingbeat")
        + f" of {ks[0]}..{ks[-1]}")
    out = Path(out_path)
    anim = FlightAnimation(rec, model, plan, states, title=caption, dpi=dpi)
    try:
        if "mp4" in fmts:
            _mp4_writer(fps)  # a missing ffmpeg fails before any frame is drawn
        files = _save_atomic(anim, {f: out.with_suffix(f".{f}") for f in fmts}, fps, progress)
    finally:
        anim.close()
    return {"files": files, "frames": len(plan), "fps": fps, "slow_motion": slow,
            "stride": plan.stride, "wingbeats": [int(ks[0]), int(ks[-1])]}
