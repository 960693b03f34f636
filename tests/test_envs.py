"""The Gymnasium environment mfi/Hover-v0: API, determinism, vector form, and the flight loop."""

import importlib
import sys
from dataclasses import replace

import gymnasium
import numpy as np
import pytest

from mfi.body import hover_state
from mfi.envs import HoverEnv, HoverVectorEnv, params_to_action  # registers mfi/Hover-v0
from mfi.errors import MfiInputError
from mfi.experiments.hover import PAPER_ATTITUDE_DEG, PAPER_POSITION_MM, run_hover
from mfi.sim import FlightStatus, simulate


def _single(**kw) -> HoverEnv:
    return gymnasium.make("mfi/Hover-v0", **kw).unwrapped


def test_check_env_passes():
    from gymnasium.utils.env_checker import check_env

    check_env(_single())  # pytest turns any checker warning into an error


def test_spaces_and_make_vec():
    env = _single()
    assert env.observation_space.dtype == np.float32 and env.observation_space.shape == (12,)
    assert np.all(np.isfinite(env.observation_space.low))
    assert env.action_space.dtype == np.float32
    assert np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)
    obs, info = env.reset(seed=3)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    assert info["status"] is FlightStatus.OK and info["state"].shape == (13,)
    vec = gymnasium.make_vec("mfi/Hover-v0", num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(vec, HoverVectorEnv) and vec.num_envs == 3
    assert vec.metadata["autoreset_mode"] is gymnasium.vector.AutoresetMode.NEXT_STEP
    obs, _ = vec.reset(seed=3)
    assert obs.shape == (3, 12) and vec.observation_space.contains(obs)


def test_missing_gymnasium_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "gymnasium", None)  # import gymnasium -> ImportError
    monkeypatch.delitem(sys.modules, "mfi.envs")
    with pytest.raises(MfiInputError, match=r'pip install "mfi\[gym\]"'):
        importlib.import_module("mfi.envs")


def _episode(env, seed, actions, options=None):
    obs, info = env.reset(seed=seed, options=options)
    out = [(obs, 0.0, info["state"])]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, info["state"]))
        if term or trunc:
            break
    return out


def test_same_seed_same_episode_and_another_seed_another():
    actions = np.random.default_rng(0).uniform(-1, 1, (8, 4)).astype(np.float32)
    a = _episode(_single(), 11, actions)
    b = _episode(_single(), 11, actions)
    c = _episode(_single(), 12, actions)
    assert len(a) == len(b) == 9
    for (oa, ra, xa), (ob, rb, xb) in zip(a, b, strict=True):
        assert np.array_equal(oa, ob) and ra == rb and np.array_equal(xa, xb)
    assert not np.allclose(a[0][2], c[0][2])
    # the start is flight 0 of mfi montecarlo: inside the default start box, at rest
    x0 = a[0][2]
    assert np.all(np.abs(x0[0:3]) <= 0.040) and np.all(x0[3:6] == 0) and np.all(x0[10:] == 0)


def test_model_errors_change_the_flight_not_the_start():
    actions = np.zeros((5, 4))
    a = _episode(_single(), 5, actions)
    b = _episode(_single(mass_error_pct=30.0), 5, actions)
    assert np.array_equal(a[0][2], b[0][2])
    assert not np.allclose(a[-1][2], b[-1][2])


def test_terminated_when_leaving_the_envelope():
    env = _single()
    x0 = hover_state(position_m=(0.999, 0.0, 0.0), velocity_mps=(5.0, 0.0, 0.0))
    env.reset(seed=0, options={"state": x0})
    obs, r, term, trunc, info = env.step(np.zeros(4))
    assert term and not trunc
    assert info["status"] is FlightStatus.TOO_FAR
    assert r == -env.config.termination_penalty
    assert np.array_equal(info["state"], x0)  # the last state inside the envelope, no NaN
    assert env.observation_space.contains(obs)
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step(np.zeros(4))


def test_truncated_at_the_time_limit_only():
    env = _single(max_wingbeats=3)
    ctl = env.task.controller
    obs, info = env.reset(seed=0, options={"state": env.task.trim_state})
    c = ctl.init()
    flags = []
    for _ in range(3):
        u, c = ctl.update(info["state"], c)
        obs, r, term, trunc, info = env.step(params_to_action(u, env.task.lo, env.task.hi))
        flags.append((term, trunc))
        assert r > 1.0  # at the trim orbit: every term near 1 and the recovery bonus
    assert flags == [(False, False), (False, False), (False, True)]
    assert info["status"] is FlightStatus.OK and info["wingbeat"] == 3


@pytest.mark.parametrize("lanes", [False, True])
def test_vector_env_equals_single_envs_across_autoreset(lanes):
    """The scalar kernel (lanes=False) gives the single environments' bits; the lane kernel,
    the default, the same actions, rewards' terms and ends, the states to rounding."""
    N, seed, kw = 3, 40, {"max_wingbeats": 4}
    vec = HoverVectorEnv(num_envs=N, lanes=lanes, **kw)
    singles = [HoverEnv(**kw) for _ in range(N)]
    X0 = np.array([hover_state(position_m=(0.999, 0.0, 0.0), velocity_mps=(5.0, 0, 0)),
                   hover_state(position_m=(0.01, 0.0, 0.0)),
                   hover_state(attitude_rad=(0.3, 0.0, 0.0))])
    obs, info = vec.reset(seed=seed, options={"state": X0})
    s_obs = [e.reset(seed=seed + i, options={"state": X0[i]})[0] for i, e in enumerate(singles)]
    assert np.array_equal(obs, np.array(s_obs))
    rng = np.random.default_rng(1)
    ended = np.zeros(N, dtype=bool)
    resets = 0
    for _ in range(11):
        A = rng.uniform(-1, 1, (N, 4)).astype(np.float32)
        obs, rew, term, trunc, info = vec.step(A)
        for i, env in enumerate(singles):
            if ended[i]:  # NEXT_STEP: this step resets the flight and ignores its action
                o, inf = env.reset()
                r, te, tr = 0.0, False, False
                assert "params" not in info or not info["_params"][i]
                resets += 1
            else:
                o, r, te, tr, inf = env.step(A[i])
                assert np.array_equal(info["params"][i], inf["params"])
            assert term[i] == te and trunc[i] == tr
            if lanes:
                np.testing.assert_allclose(obs[i], o, rtol=1e-6, atol=1e-9)  # float32
                assert rew[i] == pytest.approx(r, rel=1e-12, abs=1e-12)
                np.testing.assert_allclose(info["state"][i], inf["state"], rtol=1e-11,
                                           atol=1e-14)
            else:
                assert np.array_equal(obs[i], o), i
                assert rew[i] == r
                assert np.array_equal(info["state"][i], inf["state"])
            assert info["status"][i] == inf["status"] and info["wingbeat"][i] == inf["wingbeat"]
            ended[i] = te or tr
    assert resets >= 5


@pytest.mark.parametrize("wind", [(0.0, 0.0, 0.0), (0.5, -0.3, 0.0)])
def test_lqr_through_the_env_reproduces_mfi_hover(wind):
    env = _single(wind_mps=wind)
    ctl, model = env.task.controller, env.task.model
    N = 200 if wind == (0.0, 0.0, 0.0) else 60
    if wind == (0.0, 0.0, 0.0):
        ref = run_hover(ctl, model, wingbeats=N).record  # mfi hover's flight
    else:
        x0 = hover_state(np.array(PAPER_POSITION_MM) * 1e-3, np.radians(PAPER_ATTITUDE_DEG))
        ref = simulate(replace(model, wind_w=wind), x0, controller=ctl, n_wingbeats=N)
    assert ref.status.ok and ref.wingbeats == N
    obs, info = env.reset(seed=0, options={"state": ref.states[0]})
    c = ctl.init()
    states, params = [info["state"]], []
    for _ in range(N):
        u, c = ctl.update(info["state"], c)  # the LQR policy: its parameters as an action
        obs, r, term, trunc, info = env.step(params_to_action(u, env.task.lo, env.task.hi))
        states.append(info["state"])
        params.append(info["params"])
        assert not term
    assert trunc == (N == env.config.max_wingbeats)
    np.testing.assert_allclose(np.array(states), ref.states, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.array(params), ref.params, rtol=1e-12, atol=1e-12)
    assert np.abs(ref.states[-1, 0:3]).max() < 2e-3 or wind != (0.0, 0.0, 0.0)


def test_bad_options_are_one_line_errors():
    with pytest.raises(MfiInputError, match="unknown mfi/Hover-v0 option"):
        HoverEnv(max_position=3)
    with pytest.raises(MfiInputError, match="max_position_mm must be below"):
        HoverEnv(max_position_mm=600.0)
    env = HoverEnv()
    with pytest.raises(MfiInputError, match="unknown reset option"):
        env.reset(seed=0, options={"position": 1})
    with pytest.raises(MfiInputError, match="outside the flight envelope"):
        env.reset(seed=0, options={"state": hover_state(position_m=(2.0, 0, 0))})
    with pytest.raises(MfiInputError, match="shape"):
        HoverVectorEnv(num_envs=2).reset(seed=0, options={"state": np.zeros(13)})


def test_reward_bonus_is_the_recovery_tolerance():
    from mfi.envs import kernel
    from mfi.experiments.hover import RECOVERY_ATTITUDE_DEG, RECOVERY_POSITION_MM

    assert kernel.BONUS_POSITION_M == RECOVERY_POSITION_MM * 1e-3
    assert kernel.BONUS_ATTITUDE_RAD == np.radians(RECOVERY_ATTITUDE_DEG)
    e = np.zeros(12)
    assert kernel.hover_reward(e, 0, 10.0) == pytest.approx(1.0 + kernel.W_BONUS)
    e[0] = 0.0021  # just outside the tolerance: no bonus
    assert kernel.hover_reward(e, 0, 10.0) < 1.0
    assert kernel.hover_reward(e, 2, 10.0) == -10.0


def test_the_family_is_an_option_with_its_lqr_limits(model):
    from mfi.controllers import build_controller

    env = _single(kinematics="antisymmetric")
    ctl, fly_model, _ = build_controller("lqr", model, kinematics="antisymmetric")
    assert env.task.model.kinematics == "antisymmetric"
    assert np.array_equal(env.task.lo, ctl.lo) and np.array_equal(env.task.hi, ctl.hi)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([-1.0, 1.0, 0.0, 1.0]))
    assert np.allclose(info["params"], [ctl.lo[0], ctl.hi[1], 0.5 * (ctl.lo[2] + ctl.hi[2]),
                                        ctl.hi[3]], rtol=0, atol=1e-12)


def test_vector_env_equals_gymnasiums_sync_vector_env():
    """Gymnasium's own NEXT_STEP autoreset (SyncVectorEnv over HoverEnv) as the reference."""
    kw = {"max_wingbeats": 3}
    sync = gymnasium.make_vec("mfi/Hover-v0", num_envs=2, vectorization_mode="sync", **kw)
    vec = gymnasium.make_vec("mfi/Hover-v0", num_envs=2, vectorization_mode="vector_entry_point",
                             lanes=False, **kw)
    assert np.array_equal(sync.reset(seed=5)[0], vec.reset(seed=5)[0])
    rng = np.random.default_rng(2)
    for _ in range(8):
        A = rng.uniform(-0.3, 0.3, (2, 4)).astype(np.float32)
        (o1, r1, te1, tr1, i1), (o2, r2, te2, tr2, i2) = sync.step(A), vec.step(A)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2)
        assert np.array_equal(te1, te2) and np.array_equal(tr1, tr2)
        assert np.array_equal(i1["state"], i2["state"])
        assert set(i1) == set(i2)
        for k in i1:
            assert np.array_equal(i1[k], i2[k]), k


def test_the_usage_example_of_docs_rl_runs():
    import re
    from pathlib import Path

    doc = Path(__file__).resolve().parents[1] / "docs" / "rl.md"
    blocks = re.findall(r"```python\n(.*?)```", doc.read_text(), flags=re.S)
    assert len(blocks) == 1
    ns: dict = {}
    exec(compile(blocks[0], "docs/rl.md", "exec"), ns)
    assert ns["obs"].shape == (16, 12) and ns["reward"].shape == (16,)
