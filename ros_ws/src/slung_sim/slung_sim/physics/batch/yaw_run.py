"""Run the compiled yaw batch: the exact loop or the SIMD loop, in threads.

:func:`run_yaw_batch` is what :func:`~slung_sim.physics.batch.yaw.simulate_yaw_batch`
calls: :mod:`yaw_batch_kernel`'s loop (libm, bit for bit with ``simulate_coupled``) or
:mod:`yaw_batch_vector`'s (SIMD across configurations, equal to rounding), over
contiguous chunks of the configurations, one thread each.
"""
from __future__ import annotations

import concurrent.futures
from collections.abc import Callable

from slung_sim.physics.arrays import FloatArray
from slung_sim.physics.batch import yaw_kernel as yaw_batch_kernel
from slung_sim.physics.batch import yaw_vector as yaw_batch_vector
from slung_sim.physics.batch.yaw_kernel import IntArray


def run_yaw_batch(staged: bool, steps: int, dt: float, threads: int, parameters: FloatArray,
                  breaks: FloatArray, counts: IntArray, tables: FloatArray, state: FloatArray,
                  status: IntArray, stop_step: IntArray, max_abs_swing: FloatArray,
                  max_yaw_change: FloatArray, history: FloatArray, exact: bool = True) -> None:
    """Advance every configuration ``steps`` steps of ``dt`` [s], in place, in ``threads`` chunks.

    Parameters
    ----------
    staged : bool
        Loads at every RK4 stage (Scheme.STAGED) or held over the step (Scheme.HELD).
    parameters : ndarray, shape (n, PARAMETER_COUNT)
        The columns ``yaw_batch_kernel.P_*``.
    breaks : ndarray, shape (n, k)
        Airload-map spline breaks [rad] (padded; ``counts[i]`` are used).
    counts : ndarray of int64, shape (n,)
        Breaks used per configuration (>= 2).
    tables : ndarray, shape (n, 3, 4, k - 1)
        Spline coefficients of C_Y, C_N, C_D, highest power first.
    state : ndarray, shape (n, 4)
        (theta, theta', psi, psi') at the start; the last state reached on return (a
        stopped run keeps the touching state, or the last finite one).
    status, stop_step : ndarray of int64, shape (n,)
        Set: STATUS_* and the index of the last state reached.
    max_abs_swing, max_yaw_change : ndarray, shape (n,)
        Set: the largest |theta| and |psi - psi_0| reached [rad].
    history : ndarray, shape (4, steps + 1, n) or (4, 0, n)
        Every step's state when it has rows (row 0 filled by the caller; rows after a
        stop repeat the last state).
    exact : bool
        True: this module's loop, libm's sin, cos and tan (simulate_coupled bit for
        bit); False: :mod:`yaw_batch_vector`'s SIMD loop (equal to rounding).
    """
    chunk, granule = yaw_batch_kernel.compiled_chunk, 1
    if not exact:
        # Whole blocks of vector lanes per thread.
        chunk, granule = yaw_batch_vector.compiled_chunk, yaw_batch_vector.LANES

    def run(part: slice) -> None:
        chunk(bool(staged), int(steps), float(dt), parameters[part], breaks[part],
                        counts[part], tables[part], state[part], status[part], stop_step[part],
                        max_abs_swing[part], max_yaw_change[part], history[:, :, part])

    run_in_chunks(run, state.shape[0], threads, granule)


def run_in_chunks(run: Callable[[slice], None], count: int, threads: int,
                  granule: int = 1) -> None:
    """``run(part)`` over ``threads`` contiguous slices of ``range(count)`` (each a multiple
    of ``granule`` long but the last), each in its own thread (the compiled loops release
    the GIL); in this thread when there is one slice. An exception in any slice is
    raised here."""
    size = -(-count // max(1, threads))
    size = -(-size // granule) * granule
    parts = [slice(lo, min(count, lo + size)) for lo in range(0, count, size)]
    if len(parts) == 1:
        run(parts[0])
        return
    with concurrent.futures.ThreadPoolExecutor(len(parts)) as pool:
        for _ in pool.map(run, parts):
            pass
