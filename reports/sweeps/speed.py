"""The speed sweep's section: survival (a walk that falls or misses its command is not) against the commanded speed."""

from __future__ import annotations

from .ladder import Level, ladder_section
from .section import SECTIONS

SECTIONS.add(ladder_section("speed", 40, Level("walk_speed", "commanded walking speed [m/s]")))
