"""The least-squares line of the gradients and the motion ratios."""
from __future__ import annotations

import math


def linear_fit(x, y) -> dict:
    """Least-squares line y = a + b x: slope, intercept, R² (None when y does not vary)."""
    n = len(x)
    xm = math.fsum(x) / n
    ym = math.fsum(y) / n
    sxx = math.fsum((xi - xm) ** 2 for xi in x)
    sxy = math.fsum((xi - xm) * (yi - ym) for xi, yi in zip(x, y))
    b = sxy / sxx
    a = ym - b * xm
    ss_res = math.fsum((yi - (a + b * xi)) ** 2 for xi, yi in zip(x, y))
    ss_tot = math.fsum((yi - ym) ** 2 for yi in y)
    r2 = None if ss_tot == 0.0 else 1.0 - ss_res / ss_tot
    return {"slope": b, "intercept": a, "r2": r2}


__all__ = ["linear_fit"]
