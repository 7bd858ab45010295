"""Everyday colour names for base colours (RGB uint8), given only when the name is reliable.

``color_name(rgb)`` maps a colour to one of ``COLOR_NAMES`` ("red", "light blue", "grey", ...)
by its HSV hue, saturation and value, or returns ``None`` when a person could reasonably call it
two different things: a greyish tint, a hue near the border of two names, a very dark colour
with some hue. The bands of each name are separated by gaps (``ColorNamingConfig``), so a colour
jittered a little around a palette entry either keeps its name or gets none, and a low-saturation
colour never gets a hue name.

``color_words(name)`` lists the ways an instruction may write a name ("grey" or "gray").
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass

# Hue bands (degrees, HSV hue, [lo, hi)) of saturated colours; hues in the gaps get no name.
HUE_BANDS: tuple[tuple[str, float, float], ...] = (
    ("red", 345.0, 372.0),  # wraps past 360 to 12
    ("orange", 18.0, 40.0),
    ("yellow", 50.0, 68.0),
    ("green", 78.0, 160.0),
    ("blue", 192.0, 250.0),
    ("purple", 262.0, 295.0),
    ("pink", 305.0, 338.0),
)
# Hue bands of pale tints (light, weakly saturated colours such as wall paints).
TINT_BANDS: tuple[tuple[str, float, float], ...] = (
    ("light pink", 340.0, 372.0),
    ("beige", 22.0, 52.0),
    ("pale yellow", 56.0, 68.0),
    ("pale green", 80.0, 160.0),
    ("light blue", 192.0, 240.0),
    ("lavender", 255.0, 300.0),
)

COLOR_NAMES: tuple[str, ...] = (
    "black",
    "dark grey",
    "grey",
    "light grey",
    "white",
    "dark brown",
    "brown",
    "light brown",
    *(name for name, _, _ in HUE_BANDS),
    *(name for name, _, _ in TINT_BANDS),
)

_SPELLINGS: dict[str, tuple[str, ...]] = {
    "grey": ("grey", "gray"),
    "dark grey": ("dark grey", "dark gray", "charcoal"),
    "light grey": ("light grey", "light gray", "pale grey"),
    "light brown": ("light brown", "tan"),
    "beige": ("beige", "cream"),
}


@dataclass(frozen=True)
class ColorNamingConfig:
    """Thresholds of ``color_name`` (HSV saturation and value in [0, 1])."""

    black_max_value: float = 0.2
    """Colours at most this bright are black whatever their hue, if their chroma is low."""
    black_max_chroma: float = 0.18
    """A dark colour with more chroma (max - min channel, in [0, 1]) than this is not black."""
    grey_max_saturation: float = 0.1
    """Colours less saturated than this are achromatic (black, grey, white)."""
    dark_grey_value: tuple[float, float] = (0.22, 0.34)
    """Value band of dark grey."""
    grey_value: tuple[float, float] = (0.38, 0.72)
    """Value band of grey."""
    light_grey_value: tuple[float, float] = (0.76, 0.85)
    """Value band of light grey."""
    white_min_value: float = 0.88
    """Achromatic colours at least this bright are white."""
    tint_saturation: tuple[float, float] = (0.13, 0.26)
    """Saturation band of pale tints ("light blue", "beige"); they must also be bright."""
    tint_min_value: float = 0.8
    """Pale tints must be at least this bright (darker weak colours are greyish: no name)."""
    hue_min_saturation: float = 0.3
    """Colours need at least this saturation to be named by their hue."""
    hue_min_chroma: float = 0.15
    """... and at least this chroma (max - min channel), so dark, dull colours get no hue."""
    brown_max_value: float = 0.75
    """Orange-yellow hues (``brown_hues``) darker than this are brown."""
    dark_brown_value: tuple[float, float] = (0.42, 0.46)
    """Browns darker than the first are dark brown, ones brighter than the second brown (a gap
    between gets no name)."""
    brown_hues: tuple[float, float] = (14.0, 52.0)
    """Hue band (degrees) in which dark colours are brown and light, dull ones light brown."""
    light_brown_saturation: tuple[float, float] = (0.3, 0.55)
    """Saturation band of light brown (bright colours in ``brown_hues``); more is orange."""
    dark_hue_min_value: float = 0.4
    """Saturated colours darker than this, outside the brown hues, get no name (navy, olive)."""
    dark_red_value: float = 0.62
    """Reds darker than this are named only when at least ``dark_red_min_saturation``
    saturated (a dull dark red is a reddish brown)."""
    dark_red_min_saturation: float = 0.6
    """See ``dark_red_value``."""
    yellow_min_value: float = 0.7
    """Yellows darker than this get no name (olive)."""


def _hsv(rgb: tuple[int, int, int]) -> tuple[float, float, float, float]:
    """Hue (degrees), saturation, value and chroma of an RGB uint8 colour."""
    r, g, b = (min(max(int(c), 0), 255) / 255.0 for c in rgb)
    h, s, v = colorsys.rgb_to_hsv(r, g, b)
    return 360.0 * h, s, v, max(r, g, b) - min(r, g, b)


def _in_band(hue: float, bands: tuple[tuple[str, float, float], ...]) -> str | None:
    for name, lo, hi in bands:
        if lo <= hue < hi or lo <= hue + 360.0 < hi:
            return name
    return None


def _between(x: float, band: tuple[float, float]) -> bool:
    return band[0] <= x < band[1]


def color_name(rgb: tuple[int, int, int], config: ColorNamingConfig | None = None) -> str | None:
    """The everyday name of an RGB uint8 colour (one of ``COLOR_NAMES``), or ``None`` when no
    name is reliable."""
    config = config or ColorNamingConfig()
    hue, sat, val, chroma = _hsv(rgb)
    if val <= config.black_max_value and chroma <= config.black_max_chroma:
        return "black"
    if sat < config.grey_max_saturation:
        if val >= config.white_min_value:
            return "white"
        for name, band in (
            ("dark grey", config.dark_grey_value),
            ("grey", config.grey_value),
            ("light grey", config.light_grey_value),
        ):
            if _between(val, band):
                return name
        return None
    if _between(sat, config.tint_saturation):
        return _in_band(hue, TINT_BANDS) if val >= config.tint_min_value else None
    if sat < config.hue_min_saturation or chroma < config.hue_min_chroma:
        return None
    if _between(hue, config.brown_hues):
        if val < config.dark_brown_value[0]:
            return "dark brown"
        if config.dark_brown_value[1] <= val < config.brown_max_value:
            return "brown"
        if val < config.brown_max_value:
            return None
        if _between(sat, config.light_brown_saturation):
            return "light brown"
    if val < config.dark_hue_min_value:
        return None
    name = _in_band(hue, HUE_BANDS)
    if name == "red" and val < config.dark_red_value and sat < config.dark_red_min_saturation:
        return None
    if name == "yellow" and val < config.yellow_min_value:
        return None
    return name


def color_words(name: str) -> tuple[str, ...]:
    """The ways an instruction may write colour ``name`` (the name itself first)."""
    return _SPELLINGS.get(name, (name,))
