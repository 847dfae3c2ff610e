"""Strict JSON: every file the platform writes parses with any JSON reader. A non-finite
float (a NaN metric, an inf) is written as null; nothing is written as bare NaN."""
from __future__ import annotations

import json
import math


def finite_or_none(obj):
    """obj with every non-finite float replaced by None (recursively through dicts, lists)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_or_none(v) for v in obj]
    return obj


def dumps(obj, **kwargs) -> str:
    return json.dumps(finite_or_none(obj), allow_nan=False, default=str, **kwargs)
