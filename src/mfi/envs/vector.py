"""The vector form of ``mfi/Hover-v0``: all flights stepped by one compiled batch kernel.

``gymnasium.make_vec("mfi/Hover-v0", num_envs=N, vectorization_mode="vector_entry_point")``
builds a :class:`HoverVectorEnv`.  Flight ``i`` behaves exactly as a :class:`HoverEnv` reset
with seed ``seed + i`` (the draws come from a generator per flight, seeded as
``Env.reset`` seeds one), and autoreset follows Gymnasium's default mode, ``NEXT_STEP``: the
step after a flight's episode ended resets it, returning its first observation with reward 0,
``terminated = truncated = False`` and the reset's info, and ignores its action.  A reset with
``options={"reset_mask": mask}`` resets only the masked flights.  Infos are dicts of arrays
with Gymnasium's ``_key`` masks; ``status`` holds :class:`~mfi.sim.status.FlightStatus` codes.
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from mfi.body import STATE_SIZE
from mfi.control.errors import ERROR_SIZE, state_error
from mfi.control.laws import COMPILED_LAWS
from mfi.control.schedule import LAYOUT as SCHEDULE_LAYOUT
from mfi.envs.kernel import batch_outcome, batch_step
from mfi.envs.task import (
    config_from_kwargs,
    draw_start,
    hover_task,
    observation,
    observation_bounds,
    params_to_action,
)
from mfi.errors import MfiInputError
from mfi.sim.lanes import lane_work, lanes_eligible, lanes_part

__all__ = ["HoverVectorEnv", "step_rates"]

#: The one-row schedule a lane step flies: the law's code, and its rows at offset 0.
SCHEDULE_CODE = COMPILED_LAWS.code("schedule")
assert SCHEDULE_LAYOUT.at.ROWS == 0


class HoverVectorEnv(VectorEnv):
    """``num_envs`` flights; the other keyword arguments are those of :class:`HoverEnv`.

    ``lanes`` (default True): step the flights with the lane-vectorised batch kernel
    (:mod:`mfi.sim.lanes`) where the model allows it, several times faster; a flight then
    equals the :class:`HoverEnv` of the same seed to rounding (about 1e-14 relative in the
    state), with the same actions, terminations and truncations.  False: the scalar kernel,
    the same bits as :class:`HoverEnv`.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, render_mode: str | None = None, lanes: bool = True,
                 **kwargs):
        if not (isinstance(num_envs, int | np.integer) and num_envs >= 1):
            raise MfiInputError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        self.num_envs = int(num_envs)
        self.config = config_from_kwargs(kwargs)
        self.task = hover_task(self.config)
        self.render_mode = render_mode
        lo, hi = observation_bounds(self.task.trim_state)
        self.single_observation_space = gym.spaces.Box(lo.astype(np.float32),
                                                       hi.astype(np.float32), dtype=np.float32)
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        N, m = self.num_envs, self.task.model
        self._span, self._n = m.span, m.numerics.steps_per_wingbeat
        self._X, self._X_next = np.zeros((N, STATE_SIZE)), np.zeros((N, STATE_SIZE))
        self._U, self._W = np.zeros((N, 4)), np.zeros((N, 6))
        self._E = np.zeros((N, ERROR_SIZE))
        self._P = np.tile(m.packed, (N, 1))
        self._T, self._K = np.zeros(N), np.zeros(N, dtype=np.int64)
        self._code, self._reward = np.zeros(N, dtype=np.int64), np.zeros(N)
        self._rngs: list[np.random.Generator | None] = [None] * N
        self._autoreset = np.zeros(N, dtype=bool)
        self._started = False
        self._lanes = _LaneStep(N, self._n) if lanes and lanes_eligible(self._P) else None

    def reset(self, *, seed: int | list | None = None, options: dict | None = None):
        """Reset all flights (or those of ``options["reset_mask"]``); ``seed`` int: ``seed + i``.

        ``options["state"]``, if given, has shape (num_envs, 13): row ``i`` starts flight ``i``.
        """
        N = self.num_envs
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        mask = np.ones(N, dtype=bool) if mask is None else np.asarray(mask)
        if mask.shape != (N,) or mask.dtype != np.bool_:
            raise MfiInputError(f"reset_mask must be a bool array of shape ({N},)")
        if seed is None or isinstance(seed, int | np.integer):
            seeds = [None if seed is None else int(seed) + i for i in range(N)]
        else:
            seeds = list(seed)
            if len(seeds) != N:
                raise MfiInputError(f"give one seed per flight ({N}), got {len(seeds)}")
        states = options.pop("state", None)
        if states is not None:
            states = np.asarray(states, dtype=float)
            if states.shape != (N, STATE_SIZE):
                raise MfiInputError(f"reset option 'state' must have shape ({N}, 13) for "
                                    f"{N} flights, got {states.shape}")
        for i in np.flatnonzero(mask):
            self._reset_one(i, seeds[i], options if states is None else
                            {**options, "state": states[i]})
        self._autoreset[mask] = False
        self._started = True
        return observation(self._E), self._infos(mask, params=False)

    def _reset_one(self, i: int, seed: int | None, options: dict | None) -> None:
        if seed is not None or self._rngs[i] is None:
            self._rngs[i], _ = seeding.np_random(seed)
        self._X[i], self._P[i] = draw_start(self._rngs[i], self.config, self.task, options)
        self._T[i], self._K[i], self._code[i] = 0.0, 0, 0
        state_error(self._X[i], self.task.trim_state, self._E[i])

    def step(self, actions):
        """One wingbeat of every flight (``actions`` (num_envs, 4) in ``[-1, 1]``)."""
        if not self._started:
            raise gym.error.ResetNeeded("call reset() before step()")
        A = np.ascontiguousarray(actions, dtype=float).reshape(self.num_envs, 4)
        active = ~self._autoreset
        if self._lanes is None:
            batch_step(self._X, A, active, self.task.lo, self.task.hi, self._P, self._span,
                       self._n, self._T, self.task.trim_state, self.config.termination_penalty,
                       self._X_next, self._U, self._W, self._E, self._code, self._reward)
        else:
            self._lanes.step(self, A, active)
        terminated = active & (self._code != 0)
        flown = active & ~terminated
        self._X[active] = self._X_next[active]
        self._T[flown] += 1.0 / self._U[flown, 3]
        self._K[flown] += 1
        truncated = flown & (self._K >= self.config.max_wingbeats)
        reward = np.where(active, self._reward, 0.0)
        for i in np.flatnonzero(self._autoreset):
            self._reset_one(i, None, None)
        self._autoreset = terminated | truncated
        return (observation(self._E), reward, terminated, truncated,
                self._infos(active, params=True))

    def _infos(self, stepped: np.ndarray, params: bool) -> dict:
        """Infos of the flights reset (``params=False``) or stepped (``stepped``)."""
        N = self.num_envs
        every = np.ones(N, dtype=bool) if params else stepped.copy()
        info = {"state": self._X.copy(), "status": self._code.copy(),
                "wingbeat": self._K.copy(), "t_s": self._T.copy()}
        out = {}
        for k, v in info.items():
            out[k], out[f"_{k}"] = v, every.copy()
        if params and stepped.any():  # as SyncVectorEnv: the key only if a flight has it
            out["params"] = np.where(stepped[:, None], self._U, 0.0)
            out["_params"] = stepped.copy()
        return out


class _LaneStep:
    """One wingbeat of the active flights on :func:`mfi.sim.lanes.lanes_part`: the action's
    parameters (as :func:`mfi.envs.kernel.step_flight` maps them) flown as a one-row schedule,
    in still air; buffers and work arrays allocated once."""

    def __init__(self, N: int, n: int):
        self.X = np.zeros((N, 2, STATE_SIZE))
        self.U, self.W, self.T = np.zeros((N, 1, 4)), np.zeros((N, 1, 6)), np.zeros((N, 2))
        self.cdata, self.c = np.zeros((N, 4)), np.zeros((N, 1))
        self.done, self.status = np.zeros(N, dtype=np.int64), np.zeros(N, dtype=np.int64)
        self.still = (np.zeros(1), np.ones(1), np.zeros((1, 0, 3)), np.zeros(N, np.int64))
        self.imp, self.i_imp = np.zeros((N, 0, 7)), np.zeros(N, dtype=np.int64)
        self.work = lane_work(N, 1, n)

    def step(self, env: HoverVectorEnv, A: np.ndarray, active: np.ndarray) -> None:
        lo, hi = env.task.lo, env.task.hi
        self.cdata[:] = lo + 0.5 * (np.clip(A, -1.0, 1.0) + 1.0) * (hi - lo)
        self.c[:] = 0.0
        self.X[:, 0], self.T[:, 0] = env._X, env._T
        self.done[:] = 0
        self.status[:] = np.where(active, 0, 1)  # a flight not stepped is skipped
        self.i_imp[:] = 0
        lanes_part(env._P, env._span, env._n, SCHEDULE_CODE, self.cdata, self.c, *self.still,
                   self.imp, self.i_imp, 0, 1, self.X, self.U, self.W, self.T, self.done,
                   self.status, *self.work)
        batch_outcome(env._X, active, self.X, self.W, self.U, self.status, env.task.trim_state,
                      env.config.termination_penalty, env._X_next, env._U, env._W, env._E,
                      env._code, env._reward)


def step_rates(num_envs: int, min_seconds: float, steps: int = 20,
               **config) -> tuple[float, float]:
    """Wingbeats per second of ``num_envs`` environments (``config``: the options of
    ``mfi/Hover-v0``) started on the trim orbit and stepped at the trim parameters, on the
    lane kernel and on the scalar one: the best of repeated runs of ``steps`` steps lasting
    ``min_seconds`` in all (compilation excluded), counting the wingbeats flown (an autoreset
    step flies none).  NaN for a model the environments refuse (a hinge)."""
    out = []
    for lanes in (True, False):
        try:
            env = HoverVectorEnv(num_envs=num_envs, lanes=lanes, max_wingbeats=10**9, **config)
        except MfiInputError:
            return float("nan"), float("nan")
        task = env.task
        A = np.tile(params_to_action(task.controller.trim_params, task.lo, task.hi),
                    (num_envs, 1))
        env.reset(seed=0, options={"state": np.tile(task.trim_state, (num_envs, 1))})
        env.step(A)  # compile
        best, total = 0.0, 0.0
        while total < min_seconds:
            flown = 0
            t = time.perf_counter()
            for _ in range(steps):
                flown += int(np.count_nonzero(~env._autoreset))  # a reset step flies nothing
                env.step(A)
            dt = time.perf_counter() - t
            best, total = max(best, flown / dt), total + dt
        out.append(best)
    return out[0], out[1]
