"""Pass bands and verdicts of the known-answer cases (docs/design.md §9): each measure of a case is
held to a band around its exact answer, which states why it is that wide; a case passes when every
measure is inside its band, fails when one is not (the reason names it and its value), and is
invalid when the measurement itself cannot be trusted (a validity gate, a robot that never slid)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

PASS, FAIL, INVALID = "pass", "fail", "invalid"
NO_PREMISE = "no premise"  # how an invalid row's reason starts when the case has no answer on this robot, on any engine


@dataclass(frozen=True)
class Band:
    """`low <= value <= high` for the measure `column`, and why so wide."""

    column: str
    label: str
    low: float
    high: float
    why: str

    def holds(self, value: float) -> bool:
        return math.isfinite(value) and self.low <= value <= self.high

    def range(self) -> str:
        return f"[{self.low:.3g}, {self.high:.3g}]"

    def text(self) -> str:
        return f"{self.label} in {self.range()}"


def verdict(values: Mapping[str, float], bands: Sequence[Band], invalid: Sequence[str] = (), notes: Sequence[str] = ()) -> dict[str, Any]:
    """The verdict columns of a row: pass, fail with the measures outside their bands, or invalid
    with the gates the measurement failed (then no measure counts)."""
    if invalid:
        return {"verdict": INVALID, "reason": "; ".join(invalid), "bands": "", "valid": False, "invalid_reasons": "; ".join(invalid)}
    outside = [
        f"{band.label} {values[band.column]:.4g}, not in [{band.low:g}, {band.high:g}]"
        for band in bands
        if not band.holds(values[band.column])
    ]
    return {
        "verdict": FAIL if outside else PASS,
        "reason": "; ".join([*notes, *outside]) or None,
        "bands": "; ".join(band.text() for band in bands),
        "valid": True,
        "invalid_reasons": None,
    }


def without_premise(why: str) -> dict[str, Any]:
    """The verdict columns of a case that is not run: on this robot its answer is not exact, `why`."""
    return verdict({}, (), [f"{NO_PREMISE}: {why}"])


def lacks_premise(reason: object) -> bool:
    return isinstance(reason, str) and reason.startswith(NO_PREMISE)
