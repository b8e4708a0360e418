"""STL: syntax (ast, parser, printer) apart from semantics (offline robustness, live monitor).

>>> from peg_studio.stl import parse, robustness
>>> float(robustness(parse("G(x >= 1)"), {"x": [2.0, 1.5, 3.0]})[0])
0.5
"""

from peg_studio.stl.ast import Formula
from peg_studio.stl.corners import check_monitorable
from peg_studio.stl.explain import Explanation, explain
from peg_studio.stl.monitor import PrefixMonitor
from peg_studio.stl.offline import (
    check_bounds,
    normalize,
    param_names,
    robustness,
    robustness_at_start_batch,
    robustness_at_start_matrix,
    robustness_batch,
    signal_names,
)
from peg_studio.stl.parser import parse
from peg_studio.stl.timestamps import resample_hold

__all__ = [
    "Explanation",
    "Formula",
    "PrefixMonitor",
    "check_bounds",
    "check_monitorable",
    "explain",
    "normalize",
    "param_names",
    "parse",
    "resample_hold",
    "robustness",
    "robustness_at_start_batch",
    "robustness_at_start_matrix",
    "robustness_batch",
    "signal_names",
]
