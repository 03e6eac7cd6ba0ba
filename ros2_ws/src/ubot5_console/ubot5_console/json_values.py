"""Numbers for JSON that browsers can parse: NaN and Inf become null (JSON has no NaN)."""

from __future__ import annotations

import math


def finite(value: float, digits: int = 4) -> float | None:
    """`value` rounded to `digits` decimals, or None when it is not finite."""
    value = float(value)
    return round(value, digits) if math.isfinite(value) else None


def finite_list(values, digits: int = 4) -> list[float | None]:
    return [finite(v, digits) for v in values]
