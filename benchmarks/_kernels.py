"""Where a jitted call's time goes, by XLA kernel kind (shared by the benchmarks).

One ``jax.profiler`` trace of a few calls; its leaf thunks are summed by kind: matmul
kernels (YNNPACK/oneDNN fusions and dots, their fused epilogues included) and every
other kernel (elementwise fusions: activations, ``exp`` passes, optimiser steps,
copies). Loops and executors, which only contain them, and host-side events are left
out. Tracing slows the calls a little, so quote the split, not its absolute times.
"""

from __future__ import annotations

import gzip
import json
import re
import tempfile
from collections.abc import Callable
from pathlib import Path

import jax

_CONTAINERS = re.compile(r"^(while|conditional|call|ThunkExecutor|CommonPjRt|Pjit|\$)")
_MATMULS = re.compile(r"^(ynn_fusion|dot|custom-call|onednn)")


def kernel_split(run: Callable[[], object], calls: int = 3) -> dict[str, float]:
    """Per call of ``run()`` (which must wait for its result): milliseconds in matmul
    and elementwise kernels and the number of elementwise kernels. One untraced call
    first, so that no compilation lands in the trace."""
    run()
    with tempfile.TemporaryDirectory() as folder:
        with jax.profiler.trace(folder, create_perfetto_trace=True):
            for _ in range(calls):
                run()
        (path,) = Path(folder).glob("**/perfetto_trace.json.gz")
        trace = json.loads(gzip.decompress(path.read_bytes()))
    events = trace["traceEvents"] if isinstance(trace, dict) else trace
    split = {"matmul_ms": 0.0, "elementwise_ms": 0.0, "elementwise_kernels": 0.0}
    for e in events:
        name = str(e.get("name", ""))
        if e.get("ph") != "X" or _CONTAINERS.match(name) or "::" in name:
            continue
        if _MATMULS.match(name):
            split["matmul_ms"] += float(e["dur"]) / 1e3
        else:
            split["elementwise_ms"] += float(e["dur"]) / 1e3
            split["elementwise_kernels"] += 1
    return {k: v / calls for k, v in split.items()}
