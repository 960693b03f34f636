"""The recovery criterion shared by the hover experiments and the sensing metrics.

A flight has recovered at wingbeat ``k`` if from ``k`` on every wingbeat boundary is within
:data:`RECOVERY_POSITION_MM` of the target and :data:`RECOVERY_ATTITUDE_DEG` of level, for at
least :data:`HOLD_WINGBEATS` wingbeats before the flight ends
(:func:`mfi.experiments.hover.recovery_metrics`; the velocity criterion of a suite without
absolute position is :func:`mfi.sensing.metrics.velocity_recovery_table`).  The values and the
held-tail test both use (:func:`held_from`) live here, below both, so that neither has to import
the other; this module imports only numpy.
"""

import numpy as np

__all__ = ["RECOVERY_POSITION_MM", "RECOVERY_ATTITUDE_DEG", "HOLD_WINGBEATS", "CHATTER_ROWS",
           "held_from"]

RECOVERY_POSITION_MM = 2.0
RECOVERY_ATTITUDE_DEG = 3.0
#: A recovery counts only if it is held this many wingbeats before the end of the flight.
HOLD_WINGBEATS = 20
#: Rows at the end of a flight over which the chatter (the residual motion) is measured.
CHATTER_ROWS = 50


def held_from(ok: np.ndarray, completed: np.ndarray | None = None, *,
              per_boundary: bool = True) -> np.ndarray:
    """First index from which ``ok`` holds to the end, for at least :data:`HOLD_WINGBEATS`
    wingbeats; -1 where it does not.

    Parameters
    ----------
    ok : (B, n) bool
        The criterion met, per wingbeat boundary (``per_boundary``: ``n = K + 1`` rows, and
        from row ``k`` on it holds ``K - k`` wingbeats) or per wingbeat (``n = K``: from
        wingbeat ``k`` on it holds ``K - k`` wingbeats).
    completed : (B,) bool, optional
        False for flights that stopped early: they never count as held.

    Returns
    -------
    (B,) int: the index ``k``, or -1.
    """
    wingbeats = ok.shape[1] - 1 if per_boundary else ok.shape[1]
    bad_after = np.flip(np.cumsum(np.flip(~ok, axis=1), axis=1), axis=1)  # bad entries >= k
    good_tail = bad_after == 0
    k = np.where(good_tail.any(axis=1), np.argmax(good_tail, axis=1), -1)
    k = np.where((k >= 0) & (wingbeats - k >= HOLD_WINGBEATS), k, -1)
    if completed is not None:
        k = np.where(np.asarray(completed), k, -1)
    return k
