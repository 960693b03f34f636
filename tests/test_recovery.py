"""The held-tail test of the recovery criteria (mfi.recovery.held_from), the one both the hover
experiments and the sensing metrics use."""

import numpy as np

from mfi.recovery import HOLD_WINGBEATS, held_from


def _reference(ok_row: np.ndarray, wingbeats: int) -> int:
    """The definition, by brute force: the first index from which every entry is ok, if the
    wingbeats from there to the end are at least HOLD_WINGBEATS; else -1."""
    for k in range(len(ok_row)):
        if ok_row[k:].all():
            return k if wingbeats - k >= HOLD_WINGBEATS else -1
    return -1


def test_held_from_is_the_first_index_of_a_long_enough_good_tail():
    rng = np.random.default_rng(3)
    n = HOLD_WINGBEATS + 15
    # random tails: a bad stretch, then a good one starting anywhere (or nowhere)
    start = rng.integers(0, n + 1, 200)
    ok = np.arange(n)[None, :] >= start[:, None]
    ok[:, :5] |= rng.random((200, 5)) < 0.5  # good entries before the last bad one count nothing
    for per_boundary, wingbeats in ((True, n - 1), (False, n)):
        k = held_from(ok, per_boundary=per_boundary)
        want = [_reference(row, wingbeats) for row in ok]
        np.testing.assert_array_equal(k, want)
    assert {-1, 0}.issubset(set(held_from(ok).tolist()))  # both outcomes were exercised


def test_the_hold_is_counted_in_wingbeats():
    # rows are boundaries: HOLD_WINGBEATS + 1 good rows span exactly HOLD_WINGBEATS wingbeats
    rows = np.r_[False, np.ones(HOLD_WINGBEATS + 1, bool)][None]
    assert held_from(rows).tolist() == [1]
    assert held_from(rows[:, 1:][:, 1:]).tolist() == [-1]  # one wingbeat short
    # entries are wingbeats: HOLD_WINGBEATS good wingbeats are enough
    beats = np.r_[False, np.ones(HOLD_WINGBEATS, bool)][None]
    assert held_from(beats, per_boundary=False).tolist() == [1]
    assert held_from(beats[:, 1:][:, 1:], per_boundary=False).tolist() == [-1]


def test_a_flight_that_stopped_early_never_holds():
    ok = np.ones((3, HOLD_WINGBEATS + 5), bool)
    assert held_from(ok).tolist() == [0, 0, 0]
    assert held_from(ok, np.array([True, False, True])).tolist() == [0, -1, 0]
