"""Offline robustness: the discrete-time quantitative semantics of rtamt 0.4.

`robustness` returns the whole robustness signal of one trace (index 0 is
the demonstration's score); `robustness_batch` scores many traces of
different lengths for one formula in a few vectorized passes (traces are
grouped by length and padded; every temporal operator sees its operands'
neutral value past each trace's end, which is exactly end-of-trace
clipping). See docs/method.md §1 and `kernels.py` for the operators.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TypeAlias

import numpy as np

from peg_studio.errors import SpecError
from peg_studio.stl import ast, kernels
from peg_studio.stl.parser import parse
from peg_studio.stl.printer import interval_text

INF = math.inf
Values: TypeAlias = np.ndarray | float
"""A term's value or a robustness: (M, L) over M traces, or a scalar (live monitor, constants)."""
_BUCKET_MAX_CELLS = 4_000_000  # cap on a padded batch (floats per signal)
_BUCKET_MAX_WASTE = 1.25  # padded cells / real cells within one batch


def as_formula(formula: str | ast.Formula) -> ast.Formula:
    """`formula` parsed if it is text."""
    if isinstance(formula, ast.Formula):
        return formula
    if isinstance(formula, str):
        return parse(formula)
    raise SpecError(f"expected STL formula text or a parsed Formula, got {type(formula).__name__}")


def signal_names(
    formula: str | ast.Formula, params: Mapping[str, object] | None = None
) -> frozenset[str]:
    """The identifiers used as values in `formula`, minus the names given in `params`."""
    given = set(params or ())
    return frozenset(
        node.name
        for node in ast.walk(as_formula(formula))
        if isinstance(node, ast.Name) and node.name not in given
    )


def _bounds(node: ast.Node) -> tuple[ast.Bound, ...]:
    interval = getattr(node, "interval", None)
    return () if interval is None else (interval.lo, interval.hi)


def param_names(formula: str | ast.Formula) -> frozenset[str]:
    """The named constants used in time bounds: these must be given in `params`."""
    return frozenset(
        bound.amount
        for node in ast.walk(as_formula(formula))
        for bound in _bounds(node)
        if isinstance(bound.amount, str)
    )


def _is_real(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def normalize(rho: Values, scale: float = 1.0) -> Values:
    """tanh(rho / scale), mapping +-inf to +-1 (docs/method.md §2); scalars stay scalars."""
    if not (_is_real(scale) and math.isfinite(scale) and scale > 0):
        raise SpecError(f"normalization scale must be a positive number, got {scale!r}")
    result = np.tanh(np.asarray(rho, dtype=np.float64) / float(scale))
    return float(result) if result.ndim == 0 else result


# --------------------------------------------------------------------- input checks


def check_params(params: Mapping[str, object] | None) -> dict[str, float]:
    checked = {}
    for name, value in (params or {}).items():
        try:
            number = float(value)  # type: ignore[arg-type]  # any value: a bad one is reported
        except (TypeError, ValueError):
            raise SpecError(f"param {name!r} must be a number, got {value!r}") from None
        if math.isnan(number):
            raise SpecError(f"param {name!r} is NaN: give it a numeric value")
        checked[str(name)] = number
    return checked


def _check_trace(
    signals: Mapping[str, object], names: frozenset[str], params: Mapping[str, float]
) -> dict[str, np.ndarray]:
    """1-D float64 views of the signals: all the same non-zero length, every name in `names`
    (the formula's value names) a signal or a param but not both, no NaN in the used ones."""
    if not isinstance(signals, Mapping):
        raise SpecError(
            f"signals must be a mapping of name -> 1-D array, got {type(signals).__name__}"
        )
    arrays: dict[str, np.ndarray] = {}
    for name, values in signals.items():
        try:
            array = np.asarray(values, dtype=np.float64)
        except (TypeError, ValueError):
            raise SpecError(f"signal {name!r} is not numeric") from None
        if array.ndim != 1:
            raise SpecError(f"signal {name!r} must be 1-D, got shape {array.shape}")
        arrays[str(name)] = array
    lengths = {name: array.shape[0] for name, array in arrays.items()}
    if len(set(lengths.values())) > 1:
        listed = ", ".join(f"{name}={length}" for name, length in lengths.items())
        raise SpecError(f"signals have unequal lengths ({listed}): give one value per sample")
    if not arrays or next(iter(lengths.values())) == 0:
        raise SpecError("empty trace: robustness needs at least one sample")
    for name in sorted(names):
        if name in params:
            if name in arrays:
                raise SpecError(f"{name!r} is both a signal and a param: rename one of them")
            continue
        if name not in arrays:
            available = ", ".join(sorted(arrays)) or "none"
            hint = f"; params: {', '.join(sorted(params))}" if params else ""
            raise SpecError(f"unknown signal {name!r}: available signals are {available}{hint}")
        if np.isnan(arrays[name].min()):  # min propagates NaN: one pass, no temporary
            first = int(np.flatnonzero(np.isnan(arrays[name]))[0])
            raise SpecError(
                f"signal {name!r} is NaN at sample {first}: fill or drop missing samples"
            )
    return arrays


def check_dt(dt: float | None) -> float | None:
    if dt is None:
        return None
    if not (_is_real(dt) and math.isfinite(dt) and dt > 0):
        raise SpecError(f"sampling period dt must be a positive number of seconds, got {dt!r}")
    return float(dt)


def _samples(bound: ast.Bound, params: Mapping[str, float], dt: float | None) -> int:
    """A bound as a whole, non-negative number of samples."""
    amount = bound.amount
    if isinstance(amount, str):
        if amount not in params:
            raise SpecError(
                f"missing param {amount!r} used as a time bound: give it in params "
                f"(peg-studio stl: --param {amount}=VALUE)"
            )
        amount = params[amount]
    shown = f"{bound.amount}{'' if bound.unit is None else ' ' + bound.unit}"
    if bound.unit in ast.UNITS:
        if dt is None:
            raise SpecError(
                f"bound {shown} has a time unit but no sampling period was given: pass dt "
                "(peg-studio stl: --dt SECONDS)"
            )
        amount = amount * ast.UNITS[bound.unit] / dt
        nearest = round(amount)
        if abs(amount - nearest) > 1e-9 * max(1.0, abs(amount)):
            raise SpecError(
                f"bound {shown} is {amount:g} samples at dt={dt:g}s: it must land on a whole sample"
            )
        amount = nearest
    if math.isinf(amount) or amount < 0 or not float(amount).is_integer():
        raise SpecError(f"bound {shown} must be a whole number of samples >= 0, got {amount!r}")
    return int(amount)


def _unitless(bound: ast.Bound) -> bool:
    """A bound whose meaning depends on the reader: no unit, and not 0 (0 is 0 in any unit)."""
    return bound.unit is None and bound.amount != 0


def check_interval_units(interval: ast.Interval, dt: float | None) -> None:
    """With a sampling period, a bound without a unit reads as samples here and as seconds
    in rtamt: refuse it, giving both readings and how to write each (docs/method.md §1.1)."""
    if dt is None or not (_unitless(interval.lo) or _unitless(interval.hi)):
        return
    readings = []
    as_samples, as_seconds = [], []
    for bound in (interval.lo, interval.hi):
        if not _unitless(bound):
            as_samples.append(bound)
            as_seconds.append(bound)
            continue
        amount = bound.amount
        as_samples.append(ast.Bound(amount, ast.SAMPLES))
        as_seconds.append(ast.Bound(amount, "s"))
        if isinstance(amount, str):
            readings.append(f"{amount} samples here, or {amount} s as rtamt reads it")
        else:
            readings.append(
                f"{amount} samples = {amount * dt:.12g} s here, "
                f"or {amount} s = {amount / dt:.12g} samples as rtamt reads it"
            )
    shown = interval_text(interval)
    raise SpecError(
        f"bounds {shown} have no unit but the signals are sampled every {dt:g} s: "
        f"{'; '.join(readings)}: write {interval_text(ast.Interval(*as_samples))} "
        f"or {interval_text(ast.Interval(*as_seconds))}"
    )


def check_bounds(formula: str | ast.Formula, dt: float | None) -> None:
    """Every bound of `formula` fits the sampling period `dt` (a task's, checked when it
    loads): units where a period exists, whole samples; bounds naming params are checked
    for units only, their values come with each trace."""
    dt = check_dt(dt)
    for node in ast.walk(as_formula(formula)):
        interval = getattr(node, "interval", None)
        if interval is None:
            continue
        check_interval_units(interval, dt)
        for bound in (interval.lo, interval.hi):
            if not isinstance(bound.amount, str):
                _samples(bound, {}, dt)


# --------------------------------------------------------------------- evaluation


@dataclass
class Evaluation:
    """What a formula is evaluated on: signals by name as (M, L) arrays (M traces padded
    to L samples; scalars for the live monitor, shape ()), params, dt and the padding."""

    signals: Mapping[str, Values]
    params: Mapping[str, float]
    dt: float | None
    shape: tuple[int, ...]
    padding: np.ndarray | None  # True past a trace's end; None when no trace is padded
    labels: Sequence[str] = ("",)  # per trace, to prefix error messages

    def full(self, value: Values) -> np.ndarray:
        return np.broadcast_to(np.asarray(value, dtype=np.float64), self.shape)

    def neutral_after_end(self, values: Values, neutral: float) -> np.ndarray:
        values = self.full(values)
        return values if self.padding is None else np.where(self.padding, neutral, values)

    def defined(self, values: Values) -> Values:
        """`values` if no sample within a trace is NaN, else a SpecError naming the first.

        NaN can only come from arithmetic (0/0, inf - inf, sqrt(-1)), so comparisons are
        checked and every other operator may assume NaN-free operands.
        """
        if isinstance(values, float):  # one sample (the live monitor): no array call
            if values == values:
                return values
        elif not np.isnan(np.min(values)):  # min propagates NaN: one pass, no temporary
            return values
        undefined = np.isnan(self.full(values))
        if self.padding is not None:
            undefined = undefined & ~self.padding
        if not undefined.any():
            return values
        problem = "robustness is undefined (NaN)"
        if undefined.ndim:
            row, sample = (int(index[0]) for index in np.nonzero(undefined))
            problem = f"{self.labels[row]}{problem} at sample {sample}"
        raise SpecError(
            f"{problem}: an arithmetic term is undefined there (0/0, inf - inf, 0 * inf, "
            "or sqrt or pow of a negative number)"
        )

    def window(self, interval: ast.Interval | None) -> tuple[int, int] | None:
        if interval is None:
            return None
        check_interval_units(interval, self.dt)
        lo = _samples(interval.lo, self.params, self.dt)
        hi = _samples(interval.hi, self.params, self.dt)
        if lo > hi:
            raise SpecError(
                f"empty interval [{lo}, {hi}] (in samples): the lower bound is above the upper"
            )
        return lo, hi


def term_values(node: ast.Expr, batch: Evaluation) -> Values:
    match node:
        case ast.Number(value):
            return value
        case ast.Name(name):
            return batch.params[name] if name in batch.params else batch.signals[name]
        case ast.Neg(operand):
            return np.negative(term_values(operand, batch))
        case ast.Abs(operand):
            return np.abs(term_values(operand, batch))
        case ast.Sqrt(operand):
            return np.sqrt(term_values(operand, batch))
        case ast.Exp(operand):
            return np.exp(term_values(operand, batch))
        case ast.Pow(base, exponent):
            return np.power(term_values(base, batch), term_values(exponent, batch))
        case ast.Extremum(op, left, right):
            ufunc = np.minimum if op == "min" else np.maximum
            return ufunc(term_values(left, batch), term_values(right, batch))
        case ast.Arith(op, left, right):
            a, b = term_values(left, batch), term_values(right, batch)
            if op == "+":
                return np.add(a, b)
            if op == "-":
                return np.subtract(a, b)
            if op == "*":
                return np.multiply(a, b)
            return np.divide(a, b)
    raise TypeError(f"not an STL term: {node!r}")


def _compare(op: str, left: Values, right: Values) -> Values:
    if op in (">", ">="):
        return np.subtract(left, right)
    if op in ("<", "<="):
        return np.subtract(right, left)
    distance = np.abs(np.subtract(left, right))
    return np.negative(distance) if op == "==" else distance


def combine(node: ast.Formula, *values: Values) -> Values:
    """Robustness of a boolean node from its operands' robustness (arrays or scalars)."""
    match node:
        case ast.Not():
            return np.negative(values[0])
        case ast.And():
            return np.minimum(values[0], values[1])
        case ast.Or():
            return np.maximum(values[0], values[1])
        case ast.Implies():
            return np.maximum(np.negative(values[0]), values[1])
        case ast.Iff() | ast.Xor():
            # rtamt's -|p - q| and |p - q|; equal operands (also two equal infinities,
            # where rtamt's inf - inf is NaN) are 0 apart
            with np.errstate(invalid="ignore"):
                distance = np.abs(np.subtract(values[0], values[1]))
            if np.isnan(np.min(distance)):  # operands are NaN-free: only inf - inf, equal
                distance = np.where(np.isnan(distance), 0.0, distance)
            return np.negative(distance) if isinstance(node, ast.Iff) else distance
    raise TypeError(f"not a boolean STL node: {node!r}")


def _reverse(values: np.ndarray) -> np.ndarray:
    return values[..., ::-1]


def evaluate(node: ast.Formula, batch: Evaluation) -> Values:
    """Robustness of `node`: an (M, L) array, or a scalar for a formula without signals."""
    match node:
        case ast.Compare(op, left, right):
            return batch.defined(_compare(op, term_values(left, batch), term_values(right, batch)))
        case ast.Not(operand):
            return combine(node, evaluate(operand, batch))
        case (
            ast.And(left, right)
            | ast.Or(left, right)
            | ast.Implies(left, right)
            | ast.Iff(left, right)
            | ast.Xor(left, right)
        ):
            return combine(node, evaluate(left, batch), evaluate(right, batch))
        case ast.Prev(operand):
            return kernels.shift(batch.full(evaluate(operand, batch)), -1, INF)
        case ast.Next(operand):
            values = batch.neutral_after_end(evaluate(operand, batch), INF)
            return kernels.shift(values, 1, INF)
        case ast.Rise(operand) | ast.Fall(operand):
            # rise: min(-p[t-1], p[t]), fall: min(p[t-1], -p[t]); at t = 0, p[-1] is
            # -inf for rise and +inf for fall, so the first sample is p (rise) or -p (fall)
            values = batch.full(evaluate(operand, batch))
            now = values if isinstance(node, ast.Rise) else np.negative(values)
            before = np.negative(kernels.shift(now, -1, -INF))
            edge: np.ndarray = np.minimum(before, now)
            return edge
        case ast.Unless(left, right, interval):
            p = batch.neutral_after_end(evaluate(left, batch), INF)
            q = batch.neutral_after_end(evaluate(right, batch), -INF)
            window = batch.window(interval)
            lo, hi = window if window is not None else (0, p.shape[-1] - 1)
            return kernels.bounded_until(p, q, lo, hi, weak=True)
        case ast.Always(operand, interval) | ast.Eventually(operand, interval):
            ufunc = np.minimum if isinstance(node, ast.Always) else np.maximum
            neutral = INF if ufunc is np.minimum else -INF
            values = batch.neutral_after_end(evaluate(operand, batch), neutral)
            window = batch.window(interval)
            if window is None:
                return kernels.suffix_extremum(values, ufunc)
            return kernels.bounded_extremum(values, *window, ufunc)
        case ast.Until(left, right, interval):
            p = batch.neutral_after_end(evaluate(left, batch), INF)
            q = batch.neutral_after_end(evaluate(right, batch), -INF)
            window = batch.window(interval)
            if window is None:
                return kernels.unbounded_until(p, q)
            return kernels.bounded_until(p, q, *window)
        case ast.Historically(operand, interval) | ast.Once(operand, interval):
            # the past operator is the future one on the reversed trace; padding past a
            # trace's end lands before its first sample there, where no window reaches
            ufunc = np.minimum if isinstance(node, ast.Historically) else np.maximum
            values = _reverse(batch.full(evaluate(operand, batch)))
            window = batch.window(interval)
            if window is None:
                return _reverse(kernels.suffix_extremum(values, ufunc))
            return _reverse(kernels.bounded_extremum(values, *window, ufunc))
        case ast.Since(left, right, interval):
            p = _reverse(batch.full(evaluate(left, batch)))
            q = _reverse(batch.full(evaluate(right, batch)))
            window = batch.window(interval)
            if window is None:
                return _reverse(kernels.unbounded_until(p, q))
            return _reverse(kernels.bounded_until(p, q, *window))
    raise TypeError(f"not an STL formula: {node!r}")


def _run(formula: ast.Formula, batch: Evaluation, lengths: Sequence[int]) -> list[np.ndarray]:
    """Evaluate one padded batch; one result per trace, cut to its length."""
    with np.errstate(all="ignore"):
        values = evaluate(formula, batch)
    # every operator returns a new array; only a constant formula comes back as a scalar
    # and a reversed (past) result as a view: those get their own contiguous copy
    if not (
        isinstance(values, np.ndarray) and values.flags.c_contiguous and values.flags.writeable
    ):
        values = np.array(batch.full(values), dtype=np.float64)
    if len(lengths) == 1 and lengths[0] == values.shape[1]:
        return [values[0]]
    return [row[:length].copy() for row, length in zip(values, lengths, strict=True)]


def robustness(
    formula: str | ast.Formula,
    signals: Mapping[str, object],
    *,
    params: Mapping[str, object] | None = None,
    dt: float | None = None,
) -> np.ndarray:
    """The robustness signal of `formula` over one trace: float64, one value per sample.

    Index 0 is the trace's robustness (>= 0 exactly when it satisfies the
    formula). `signals` maps names to equal-length 1-D arrays (never
    modified); `params` gives named constants used in comparisons and bounds;
    `dt` (seconds per sample) converts bounds written with a unit. Every
    operator costs O(N) whatever its window. Dividing by zero gives +-inf; an
    undefined term (0/0, inf - inf) is a SpecError naming the sample.

    >>> robustness("F[0, 2](x > 1)", {"x": [0.0, 3.0, 1.5, 0.5]}).tolist()
    [2.0, 2.0, 0.5, -0.5]
    """
    formula = as_formula(formula)
    batch, length = single_trace_batch(formula, signals, params, dt)
    return _run(formula, batch, [length])[0]


def single_trace_batch(
    formula: ast.Formula,
    signals: Mapping[str, object],
    params: Mapping[str, object] | None,
    dt: float | None,
) -> tuple[Evaluation, int]:
    """One trace checked and laid out as a batch of one row, and its length: what `robustness`
    evaluates and `explain` traces."""
    params_checked = check_params(params)
    arrays = _check_trace(signals, signal_names(formula), params_checked)
    length = next(iter(arrays.values())).shape[0]
    batch = Evaluation(
        {name: array[None, :] for name, array in arrays.items()},
        params_checked,
        check_dt(dt),
        (1, length),
        None,
    )
    return batch, length


def _buckets(lengths: Sequence[int]) -> list[list[int]]:
    """Trace indices grouped by similar length, so that padding wastes little."""
    order = sorted(range(len(lengths)), key=lambda index: lengths[index])
    buckets: list[list[int]] = []
    cells = 0
    for index in order:
        length = lengths[index]
        if buckets:
            count = len(buckets[-1]) + 1
            padded = count * length
            if padded <= _BUCKET_MAX_WASTE * (cells + length) and padded <= _BUCKET_MAX_CELLS:
                buckets[-1].append(index)
                cells += length
                continue
        buckets.append([index])
        cells = length
    return buckets


def robustness_batch(
    formula: str | ast.Formula,
    traces: Sequence[Mapping[str, object]],
    *,
    params: Mapping[str, object] | Sequence[Mapping[str, object]] | None = None,
    dt: float | None = None,
) -> list[np.ndarray]:
    """`robustness` of one formula over many traces (any lengths), in a few vectorized passes.

    `params` is one mapping for all traces or a sequence with one per trace.
    Returns one robustness signal per trace, in order.
    """
    (signals,) = _robustness_batches([as_formula(formula)], traces, params, dt)
    return signals


def _robustness_batches(
    formulas: Sequence[ast.Formula],
    traces: Sequence[Mapping[str, object]],
    params: Mapping[str, object] | Sequence[Mapping[str, object]] | None,
    dt: float | None,
) -> list[list[np.ndarray]]:
    """Per formula, its robustness signal for every trace: the traces are checked and
    stacked once for all the formulas (the signals any of them reads)."""
    if isinstance(params, Mapping) or params is None:
        per_trace = [params] * len(traces)
    else:
        per_trace = list(params)
        if len(per_trace) != len(traces):
            raise SpecError(
                f"got {len(per_trace)} params mappings for {len(traces)} traces: give one per trace"
            )
    dt = check_dt(dt)
    names = frozenset().union(*(signal_names(formula) for formula in formulas))
    checked = []
    groups: dict[tuple[tuple[str, float], ...], list[int]] = {}
    for index, (trace, trace_params) in enumerate(zip(traces, per_trace, strict=True)):
        trace_params = check_params(trace_params)
        try:
            arrays = _check_trace(trace, names, trace_params)
        except SpecError as error:
            raise SpecError(f"trace {index}: {error}") from None
        checked.append((arrays, trace_params))
        groups.setdefault(tuple(sorted(trace_params.items())), []).append(index)
    used = sorted(names)
    results: list[dict[int, np.ndarray]] = [{} for _ in formulas]
    for members in groups.values():
        group_params = checked[members[0]][1]
        lengths_all = [next(iter(checked[i][0].values())).shape[0] for i in members]
        for bucket in _buckets(lengths_all):
            indices = [members[i] for i in bucket]
            lengths = [lengths_all[i] for i in bucket]
            width = max(lengths)
            stacked = {}
            for name in used:
                if name in group_params:
                    continue
                rows = np.empty((len(indices), width))
                for row, index in zip(rows, indices, strict=True):
                    values = checked[index][0][name]
                    row[: values.shape[0]] = values
                    row[values.shape[0] :] = values[-1]
                stacked[name] = rows
            padding = None
            if min(lengths) != width:
                padding = np.arange(width)[None, :] >= np.asarray(lengths)[:, None]
            labels = [f"trace {index}: " for index in indices]
            shape = (len(indices), width)
            for formula, formula_results in zip(formulas, results, strict=True):
                batch = Evaluation(stacked, group_params, dt, shape, padding, labels)
                for index, result in zip(indices, _run(formula, batch, lengths), strict=True):
                    formula_results[index] = result
    return [[found[index] for index in range(len(traces))] for found in results]


def robustness_at_start_batch(
    formula: str | ast.Formula,
    traces: Sequence[Mapping[str, object]],
    *,
    params: Mapping[str, object] | Sequence[Mapping[str, object]] | None = None,
    dt: float | None = None,
) -> np.ndarray:
    """Each trace's robustness at t = 0 (its score), one float64 per trace."""
    scores: np.ndarray = robustness_at_start_matrix([formula], traces, params=params, dt=dt)[:, 0]
    return scores


def robustness_at_start_matrix(
    formulas: Sequence[str | ast.Formula],
    traces: Sequence[Mapping[str, object]],
    *,
    params: Mapping[str, object] | Sequence[Mapping[str, object]] | None = None,
    dt: float | None = None,
) -> np.ndarray:
    """``rho[i, j]``: trace i's robustness at t = 0 for formula j, the traces checked and
    stacked once for all the formulas (a task's specs over a batch of sessions)."""
    parsed = [as_formula(formula) for formula in formulas]
    rho = np.empty((len(traces), len(parsed)))
    for j, signals in enumerate(_robustness_batches(parsed, traces, params, dt)):
        rho[:, j] = [float(signal[0]) for signal in signals]
    return rho
