"""Linear-time numpy kernels for the temporal operators, along the last axis.

Every function takes arrays of shape (M, N) (M traces of N samples, already
padded with the operator's neutral value where a trace is shorter) and returns
a new array of the same shape; inputs are never written to. Windows are
clipped at the end of the trace, as rtamt's discrete-time offline semantics
does: an empty `min` is +inf and an empty `max` is -inf.

Costs are O(M N) whatever the window width: sliding min/max by doubling for
windows up to SHORT_WINDOW samples (at most 10 vectorized passes) and by van
Herk / Gil-Werman beyond (block prefix and suffix extrema, a constant number
of passes); unbounded always/eventually by one `accumulate`; unbounded until
by a chunked backward recursion (clamp composition); bounded until by blocks
of the window width: a witness in the own block (a segmented until) or in the
next one (block suffix min of p, then a block prefix until), in one sweep over
the block offsets for narrow windows. No intermediate array is larger than a
few times the input, and long traces go through in cache-sized pieces.
"""

from __future__ import annotations

import math

import numpy as np

INF = math.inf
SHORT_WINDOW = 1024  # sliding windows up to this wide: doubling instead of van Herk
WINDOW_PIECE = 1 << 16  # samples per piece of a doubling window pass: stays in cache
UNTIL_SEGMENT = 1 << 17  # samples per pass of the unbounded until: intermediates stay in cache
NARROW_UNTIL = 256  # bounded until windows up to this wide: one sweep over block offsets


def _identity(ufunc: np.ufunc) -> float:
    return INF if ufunc is np.minimum else -INF


def _pad_last(x: np.ndarray, total: int, value: float) -> np.ndarray:
    """x padded with `value` along the last axis to length `total` (a new array)."""
    out = np.full((*x.shape[:-1], total), value)
    out[..., : x.shape[-1]] = x
    return out


def scan(x: np.ndarray, ufunc: np.ufunc, *, reverse: bool = False) -> np.ndarray:
    """Running extremum along the last axis: prefix (or suffix, with `reverse`) min/max."""
    out = np.empty(x.shape)
    if reverse:  # written through a reversed view, so the result is contiguous
        ufunc.accumulate(x[..., ::-1], axis=-1, out=out[..., ::-1])
    else:
        ufunc.accumulate(x, axis=-1, out=out)
    return out


def shift(x: np.ndarray, offset: int, fill: float) -> np.ndarray:
    """out[t] = x[t + offset] along the last axis, `fill` where t + offset is off the trace
    (offset -1: `prev`, offset 1: `next`)."""
    out = np.empty(x.shape)
    n = x.shape[-1]
    if offset > 0:
        out[..., : max(n - offset, 0)] = x[..., offset:]
        out[..., max(n - offset, 0) :] = fill
    else:
        out[..., -offset:] = x[..., : n + offset]
        out[..., : min(-offset, n)] = fill
    return out


def suffix_extremum(x: np.ndarray, ufunc: np.ufunc) -> np.ndarray:
    """out[t] = ufunc-reduce of x[t:] (unbounded always/eventually)."""
    return scan(x, ufunc, reverse=True)


def window_extremum(x: np.ndarray, width: int, ufunc: np.ufunc) -> np.ndarray:
    """out[s] = ufunc-reduce of x[s : s + width], clipped at the end.

    Windows up to SHORT_WINDOW samples: doubling, at most 10 vectorized passes
    (min and max are idempotent, so two overlapping power-of-two windows
    cover any width). Wider windows: van Herk / Gil-Werman, a constant
    number of passes whatever the width.
    """
    n = x.shape[-1]
    if width <= 1:
        return np.array(x, dtype=np.float64)
    if width >= n:
        return suffix_extremum(x, ufunc)
    if width <= SHORT_WINDOW:
        # cache-sized pieces of the trace (overlapping by the window) keep the passes in cache
        rows = int(np.prod(x.shape[:-1], dtype=np.int64))
        piece = max(WINDOW_PIECE // rows, 4 * width)
        if n <= 2 * piece:
            return _doubling_window(x, width, ufunc)
        out = np.empty(x.shape)
        for start in range(0, n, piece):
            stop = min(start + piece, n)
            values = _doubling_window(x[..., start : stop + width - 1], width, ufunc)
            out[..., start:stop] = values[..., : stop - start]
        return out
    lead = x.shape[:-1]
    blocks = -(-(n + width - 1) // width)
    padded = _pad_last(x, blocks * width, _identity(ufunc)).reshape(*lead, blocks, width)
    prefix = scan(padded, ufunc).reshape(*lead, blocks * width)
    suffix = scan(padded, ufunc, reverse=True).reshape(*lead, blocks * width)
    result: np.ndarray = ufunc(suffix[..., :n], prefix[..., width - 1 : width - 1 + n])
    return result


def _doubling_window(x: np.ndarray, width: int, ufunc: np.ufunc) -> np.ndarray:
    """`window_extremum` by doubling the window, clipped at the end of `x`."""
    n = x.shape[-1]
    current, spare = np.array(x, dtype=np.float64), np.empty(x.shape)
    span = 1
    while span < width:
        # windows of `span` -> windows of min(2 span, width) (ping-pong between two buffers)
        step = min(span, width - span)
        ufunc(current[..., : n - step], current[..., step:], out=spare[..., : n - step])
        spare[..., n - step :] = current[..., n - step :]
        current, spare = spare, current
        span += step
    return current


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
    # Python-level steps: `chunk` numpy calls plus n / chunk scalar steps, the cheaper
    # kind (measured best near sqrt(n / 16)); the vector work is the same for any chunk.
    return max(1, math.isqrt(n // 16))


def unbounded_until(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """y[t] = max over t' >= t of min(q[t'], min p[t..t'-1]).

    The recursion y[t] = max(q[t], min(p[t], y[t+1])) (y[N] = -inf) composes
    clamps, and a composition of clamps is a clamp: within a chunk of the
    trace, y = clamp(y entering the chunk from the right, lo, hi) where lo and
    hi are the chunk-local recursions started from -inf and +inf. So: one
    backward sweep over the offsets within a chunk (vectorized over all chunks
    and traces), one sweep over the chunks to find the entering values, and
    one vectorized clamp. O(N) work in O(sqrt N) Python-level steps. Long
    traces go through in cache-sized segments, last segment first.
    """
    shape = p.shape
    n = shape[-1]
    rows = int(np.prod(shape[:-1], dtype=np.int64))
    p2, q2 = p.reshape(rows, n), q.reshape(rows, n)
    result = np.empty((rows, n))
    entering = np.full(rows, -INF)
    segment = max(UNTIL_SEGMENT // rows, 1024)
    for start in range(max(n - segment, 0), -segment, -segment):
        begin = max(start, 0)
        stop = start + segment
        entering = _until_segment(
            p2[:, begin:stop], q2[:, begin:stop], entering, result[:, begin:stop]
        )
    return result.reshape(shape)


def _until_segment(
    p2: np.ndarray, q2: np.ndarray, entering: np.ndarray, out: np.ndarray
) -> np.ndarray:
    """The until recursion over (rows, n) arrays with y = `entering` just past their end,
    written into `out`; returns y at their first sample."""
    rows, n = p2.shape
    chunk = _chunk_size(n)
    chunks = n // chunk
    full = chunks * chunk
    # the partial chunk at the end, directly (Python floats for one trace: faster than numpy)
    if rows == 1:
        current = float(entering[0])
        tail = [0.0] * (n - full)
        p_tail, q_tail = p2[0, full:].tolist(), q2[0, full:].tolist()
        for index in range(n - full - 1, -1, -1):  # comparisons: operands are NaN-free
            p_value, q_value = p_tail[index], q_tail[index]
            if current > p_value:
                current = p_value
            if current < q_value:
                current = q_value
            tail[index] = current
        out[0, full:] = tail
        y = np.array([current])
    else:
        y = entering
        for index in range(n - 1, full - 1, -1):
            y = np.maximum(q2[:, index], np.minimum(p2[:, index], y))
            out[:, index] = y
    # offsets major, so that each step below reads and writes contiguous memory;
    # the chunks of all traces side by side
    p_cols = p2[:, :full].reshape(rows * chunks, chunk).T.copy()
    q_cols = q2[:, :full].reshape(rows * chunks, chunk).T.copy()
    bounds = np.empty((chunk + 1, 2, rows * chunks))
    bounds[chunk, 0] = -INF
    bounds[chunk, 1] = INF
    for offset in range(chunk - 1, -1, -1):
        step = bounds[offset]
        np.minimum(p_cols[offset], bounds[offset + 1], out=step)
        np.maximum(q_cols[offset], step, out=step)
    # each chunk is the clamp [low, high]; find the value entering each chunk from the right
    low, high = bounds[0, 0].reshape(rows, chunks), bounds[0, 1].reshape(rows, chunks)
    chunk_entering = np.empty((rows, chunks))
    if rows == 1:
        lows, highs = low[0].tolist(), high[0].tolist()
        values = [0.0] * chunks
        current = float(y[0])
        for index in range(chunks - 1, -1, -1):
            values[index] = current
            if current < lows[index]:
                current = lows[index]
            elif current > highs[index]:
                current = highs[index]
        chunk_entering[0] = values
        first = np.array([current])
    else:
        first = y
        for index in range(chunks - 1, -1, -1):
            chunk_entering[:, index] = first
            first = np.minimum(np.maximum(first, low[:, index]), high[:, index])
    clamped = np.maximum(bounds[:chunk, 0], chunk_entering.reshape(rows * chunks))
    np.minimum(clamped, bounds[:chunk, 1], out=clamped)
    out[:, :full] = clamped.T.reshape(rows, full)
    return first


def bounded_until(
    p: np.ndarray, q: np.ndarray, lo: int, hi: int, *, weak: bool = False
) -> np.ndarray:
    """y[t] = max over t' in [t+lo, min(t+hi, N-1)] of min(q[t'], min p[t..t'-1]); -inf if empty.

    With `weak` (unless), the max also takes min p[t..min(t+hi, N-1)] (left held
    throughout the window), never empty.

    p is required on [t, t+lo) whatever the witness, so y[t] = min(G[0,lo-1] p,
    U0[t+lo]) with U0 the until over the window [0, hi-lo] (weak: the weak until,
    +inf past the end). U0 is computed on blocks of the window width w: a witness
    in the own block is the until restricted to the block (a segmented unbounded
    until), a witness in the next block is min(suffix-min of p in the own block,
    prefix until in the next block); the weak until also takes, for the window's
    end in the next block, min(suffix-min of p in the own block, prefix-min of p
    in the next one).
    """
    n = p.shape[-1]
    if lo > n - 1:
        if weak:
            return suffix_extremum(p, np.minimum)
        return np.full(p.shape, -INF)
    p_tail, q_tail = p[..., lo:], q[..., lo:]
    if hi >= n - 1:
        inner = unbounded_until(p_tail, q_tail)
        if weak:
            np.maximum(inner, suffix_extremum(p_tail, np.minimum), out=inner)
    else:
        width = hi - lo + 1
        if width <= NARROW_UNTIL:
            inner = _narrow_window_until(p_tail, q_tail, width, weak)
        else:
            inner = _window_until(p_tail, q_tail, width)
            if weak:
                np.maximum(inner, window_extremum(p_tail, width, np.minimum), out=inner)
    if lo == 0:
        return inner
    before = bounded_extremum(p, 0, lo - 1, np.minimum)
    # past the end only [t, t+lo) is left: empty until, or left held to the end (weak)
    out = np.array(before) if weak else np.full(p.shape, -INF)
    np.minimum(before[..., : n - lo], inner, out=out[..., : n - lo])
    return out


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
    p_rest = scan(pb, np.minimum, reverse=True)
    p_before = np.empty_like(pb)
    p_before[..., 0] = INF
    p_before[..., 1:] = scan(pb[..., :-1], np.minimum)
    reach = scan(np.minimum(qb, p_before), np.maximum)
    result = own[..., :blocks, :]
    result[..., 1:] = np.maximum(
        result[..., 1:], np.minimum(p_rest[..., :blocks, 1:], reach[..., 1:, :-1])
    )
    return result.reshape(*lead, blocks * width)[..., :n]


def _narrow_window_until(p: np.ndarray, q: np.ndarray, width: int, weak: bool) -> np.ndarray:
    """`_window_until` for narrow windows (and its weak form, see `bounded_until`): the same
    block decomposition, computed by one Python-level sweep over the `width` offsets, each
    step a contiguous vector operation across all blocks (offsets-major layout)."""
    lead, n = p.shape[:-1], p.shape[-1]
    blocks = -(-n // width)
    total = (blocks + 1) * width  # one extra block so the last block has a successor
    p_cols = _pad_last(p, total, INF).reshape(-1, width).T.copy()  # (width, all blocks)
    q_cols = _pad_last(q, total, -INF).reshape(-1, width).T.copy()
    count = p_cols.shape[1]
    own = np.empty((width + 1, count))  # witness in the own block, from offset r on
    rest = np.empty((width + 1, count))  # min p over offsets r.. of the own block
    own[width], rest[width] = -INF, INF
    for offset in range(width - 1, -1, -1):
        np.minimum(p_cols[offset], own[offset + 1], out=own[offset])
        np.maximum(q_cols[offset], own[offset], out=own[offset])
        np.minimum(p_cols[offset], rest[offset + 1], out=rest[offset])
    reach = np.empty((width, count))  # best witness in a block up to offset r, from its start
    held = np.empty((width, count)) if weak else None  # min p over a block's offsets 0..r
    reach[0] = q_cols[0]
    p_so_far = p_cols[0].copy()
    for offset in range(1, width):
        if held is not None:
            held[offset - 1] = p_so_far
        np.minimum(q_cols[offset], p_so_far, out=reach[offset])
        np.maximum(reach[offset], reach[offset - 1], out=reach[offset])
        np.minimum(p_so_far, p_cols[offset], out=p_so_far)
    result = own[:width]
    # start at offset r >= 1 of a block, witness at offset < r of the next block
    if held is not None:  # or left held up to offset r - 1 of the next block
        np.maximum(reach[: width - 1], held[: width - 1], out=reach[: width - 1])
        np.maximum(result[0], rest[0], out=result[0])  # the window is the whole own block
    next_block = np.minimum(rest[1:width, :-1], reach[: width - 1, 1:])
    np.maximum(result[1:, :-1], next_block, out=result[1:, :-1])
    result = result.T.reshape(*lead, blocks + 1, width)[..., :blocks, :]
    return result.reshape(*lead, blocks * width)[..., :n]
