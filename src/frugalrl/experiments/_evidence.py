"""Re-export of :mod:`frugalrl.runner.evidence` (kept while experiments migrate)."""

from frugalrl.runner.evidence import compare, decide, mean_interval, part

__all__ = ["compare", "decide", "mean_interval", "part"]
