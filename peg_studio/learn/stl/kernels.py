"""Linear-time numpy kernels for the temporal operators, along the last axis.

Every function takes arrays of shape (M, N) (M traces of N samples, already
padded with the operator's neutral value where a trace is shorter) and returns
a new array of the same shape; inputs are never written to. Windows are
clipped at the end of the trace, as rtamt's discrete-time offline semantics
does: an empty `min` is +inf and an empty `max` is -inf.

Costs are O(M N) whatever the window width: sliding min/max by van Herk /
Gil-Werman (block prefix and suffix extrema, `ufunc.accumulate` on a
reshaped array); unbounded until by a chunked backward recursion; bounded
until by blocks of the window width combining a segmented unbounded until
with block prefix/suffix extrema.
"""

from __future__ import annotations

import math

import numpy as np

INF = math.inf


def _identity(ufunc: np.ufunc) -> float:
    return INF if ufunc is np.minimum else -INF


def suffix_extremum(x: np.ndarray, ufunc: np.ufunc) -> np.ndarray:
    """out[t] = ufunc-reduce of x[t:] (unbounded always/eventually)."""
    return ufunc.accumulate(x[..., ::-1], axis=-1)[..., ::-1]


def _pad_last(x: np.ndarray, total: int, value: float) -> np.ndarray:
    """x padded with `value` along the last axis to length `total` (a new array)."""
    out = np.full((*x.shape[:-1], total), value)
    out[..., : x.shape[-1]] = x
    return out


def window_extremum(x: np.ndarray, width: int, ufunc: np.ufunc) -> np.ndarray:
    """out[s] = ufunc-reduce of x[s : s + width], clipped at the end (van Herk / Gil-Werman)."""
    n = x.shape[-1]
    if width <= 1:
        return x.copy()
    if width >= n:
        return suffix_extremum(x, ufunc)
    blocks = -(-(n + width - 1) // width)
    padded = _pad_last(x, blocks * width, _identity(ufunc)).reshape(*x.shape[:-1], blocks, width)
    prefix = ufunc.accumulate(padded, axis=-1).reshape(*x.shape[:-1], blocks * width)
    suffix = ufunc.accumulate(padded[..., ::-1], axis=-1)[..., ::-1]
    suffix = suffix.reshape(*x.shape[:-1], blocks * width)
    return ufunc(suffix[..., :n], prefix[..., width - 1 : width - 1 + n])


def bounded_extremum(x: np.ndarray, lo: int, hi: int, ufunc: np.ufunc) -> np.ndarray:
    """out[t] = ufunc-reduce of x[t+lo .. min(t+hi, N-1)], identity when t+lo > N-1.

    `always[lo,hi]` with np.minimum, `eventually[lo,hi]` with np.maximum.
    """
    n = x.shape[-1]
    identity = _identity(ufunc)
    if lo > n - 1:
        return np.full(x.shape, identity)
    tail = x[..., lo:]
    inner = (
        suffix_extremum(tail, ufunc) if hi >= n - 1 else window_extremum(tail, hi - lo + 1, ufunc)
    )
    return _pad_last(inner, n, identity) if lo else inner


def _chunk_size(n: int) -> int:
    # Python-level iterations are chunk + n / chunk; vector work is fixed.
    return max(1, math.isqrt(n // 2))


def unbounded_until(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """y[t] = max over t' >= t of min(q[t'], min p[t..t'-1]).

    The recursion y[t] = max(q[t], min(p[t], y[t+1])) (y[N] = -inf) composes
    clamps, and a composition of clamps is a clamp: within a chunk, y is
    clamp(y_entering, lo, hi) where lo and hi are the chunk-local recursions
    started from -inf and +inf. So: one backward sweep over the chunk offsets
    (vectorized over all chunks and traces), one scalar sweep over the chunks,
    and one vectorized clamp.
    """
    shape = p.shape
    n = shape[-1]
    chunk = _chunk_size(n)
    chunks = -(-n // chunk)
    rows = int(np.prod(shape[:-1], dtype=np.int64))
    # padding p = q = -inf makes y = -inf there, which is y[N]
    p3 = _pad_last(p.reshape(rows, n), chunks * chunk, -INF).reshape(rows, chunks, chunk)
    q3 = _pad_last(q.reshape(rows, n), chunks * chunk, -INF).reshape(rows, chunks, chunk)
    p_cols = np.ascontiguousarray(np.moveaxis(p3, -1, 0))
    q_cols = np.ascontiguousarray(np.moveaxis(q3, -1, 0))
    bounds = np.empty((chunk, 2, rows, chunks))
    state = np.empty((2, rows, chunks))
    state[0] = -INF
    state[1] = INF
    for offset in range(chunk - 1, -1, -1):
        np.minimum(p_cols[offset], state, out=state)
        np.maximum(q_cols[offset], state, out=state)
        bounds[offset] = state
    low_start, high_start = bounds[0, 0], bounds[0, 1]
    entering = np.empty((rows, chunks))
    if rows == 1:
        lows, highs = low_start[0].tolist(), high_start[0].tolist()
        current = -INF
        values = [0.0] * chunks
        for index in range(chunks - 1, -1, -1):
            values[index] = current
            current = min(max(current, lows[index]), highs[index])
        entering[0] = values
    else:
        current = np.full(rows, -INF)
        for index in range(chunks - 1, -1, -1):
            entering[:, index] = current
            current = np.minimum(np.maximum(current, low_start[:, index]), high_start[:, index])
    result = np.maximum(bounds[:, 0], entering[None])
    np.minimum(result, bounds[:, 1], out=result)
    result = np.moveaxis(result, 0, -1).reshape(rows, chunks * chunk)[:, :n]
    return result.reshape(shape)


def bounded_until(p: np.ndarray, q: np.ndarray, lo: int, hi: int) -> np.ndarray:
    """y[t] = max over t' in [t+lo, min(t+hi, N-1)] of min(q[t'], min p[t..t'-1]); -inf if empty.

    p is required on [t, t+lo) whatever the witness, so y[t] = min(G[0,lo-1] p,
    U0[t+lo]) with U0 the until over the window [0, hi-lo]. U0 is computed on
    blocks of the window width w: a witness in the own block is the until
    restricted to the block (a segmented unbounded until), a witness in the
    next block is min(suffix-min of p in the own block, prefix until in the
    next block).
    """
    n = p.shape[-1]
    if lo > n - 1:
        return np.full(p.shape, -INF)
    p_tail, q_tail = p[..., lo:], q[..., lo:]
    if hi >= n - 1:
        inner = unbounded_until(p_tail, q_tail)
    else:
        inner = _window_until(p_tail, q_tail, hi - lo + 1)
    if lo == 0:
        return inner
    before = bounded_extremum(p, 0, lo - 1, np.minimum)[..., : n - lo]
    return _pad_last(np.minimum(before, inner), n, -INF)


def _window_until(p: np.ndarray, q: np.ndarray, width: int) -> np.ndarray:
    """y[s] = max over t' in [s, s+width-1] (clipped) of min(q[t'], min p[s..t'-1])."""
    lead, n = p.shape[:-1], p.shape[-1]
    blocks = -(-n // width)
    total = (blocks + 1) * width  # one extra block so the last block has a successor
    pb = _pad_last(p, total, INF)
    qb = _pad_last(q, total, -INF)
    # witness in the own block: the recursion restarts at every block end
    p_reset = pb.copy()
    p_reset[..., width - 1 :: width] = -INF
    own = unbounded_until(p_reset, qb).reshape(*lead, blocks + 1, width)
    pb = pb.reshape(*lead, blocks + 1, width)
    qb = qb.reshape(*lead, blocks + 1, width)
    # witness in the next block at offset r' < r: min p over the rest of the own block,
    # then p from the next block's start up to the witness
    p_rest = np.minimum.accumulate(pb[..., ::-1], axis=-1)[..., ::-1]
    p_before = np.empty_like(pb)
    p_before[..., 0] = INF
    np.minimum.accumulate(pb[..., :-1], axis=-1, out=p_before[..., 1:])
    reach = np.maximum.accumulate(np.minimum(qb, p_before), axis=-1)
    result = own[..., :blocks, :]
    result[..., 1:] = np.maximum(
        result[..., 1:], np.minimum(p_rest[..., :blocks, 1:], reach[..., 1:, :-1])
    )
    return result.reshape(*lead, blocks * width)[..., :n]
