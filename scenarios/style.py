"""One colour per engine, shared by the Rerun recordings and the report's plots, so that an engine
looks the same everywhere."""

from __future__ import annotations

import zlib

# Matplotlib's tab10, as RGB bytes.
PALETTE: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
)
ENGINE_COLORS: dict[str, tuple[int, int, int]] = {"mujoco": PALETTE[0], "pybullet": PALETTE[1], "dart": PALETTE[2]}


def engine_color(engine: str) -> tuple[int, int, int]:
    """A stable colour; an engine not listed gets one from its name (crc32, not hash(): stable across runs)."""
    return ENGINE_COLORS.get(engine, PALETTE[3 + zlib.crc32(engine.encode()) % (len(PALETTE) - 3)])


def engine_color_hex(engine: str) -> str:
    return "#{:02x}{:02x}{:02x}".format(*engine_color(engine))


def shades(color: tuple[int, int, int], count: int) -> list[tuple[int, int, int]]:
    """`count` variants of a colour, dark to light, for the components of one engine's vector."""
    if count == 1:
        return [color]
    out = []
    for i in range(count):
        f = -0.45 + 0.9 * i / (count - 1)  # < 0 darkens towards black, > 0 lightens towards white
        out.append(tuple(int(round(c * (1 + f))) if f < 0 else int(round(c + (255 - c) * f)) for c in color))
    return out  # type: ignore[return-value]
