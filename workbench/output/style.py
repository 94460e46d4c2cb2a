"""The rules every view of the project follows, shared by the recordings (``recording``) and the
PNG figures (``figures``, ``campaign_figures``): one colour per orbit, one per attitude mode in
campaigns, and title lengths that fit the cell a view gets.  Pure data and arithmetic: no Rerun,
no matplotlib.

* **Colour per orbit.**  Orbit I is orange, orbit II cyan, in every recording and figure, whatever
  the order of the runs.  Further runs of the same orbit in one view (atmosphere variants, ξ
  values, the Ox2 = −OX2 variant) get shades of their orbit's colour in the order given (the
  first the full colour), named in the key ("light orange").
* **Colour per mode** where the runs are a campaign over many epochs (no orbit I or II): solar red,
  orbital blue.
* **Titles that fit.**  The viewer cuts a view's title at its cell's width less its buttons; a
  title must fit ``title_chars(cell_px)`` characters (measured on the native viewer's font:
  ~6.5 px per character, 120 px of icons and buttons).  Titles lead with the quantity and its
  unit; the run, mode and window go to the column's first view, the tab or the key.
"""
from __future__ import annotations

# RGB on the viewer's dark background and on white paper alike
ORBIT_COLORS = {"I": (255, 150, 30), "II": (40, 200, 255)}          # orange, cyan
ORBIT_COLOR_WORDS = {"I": "orange", "II": "cyan"}
OTHER_COLOR, OTHER_WORD = (200, 130, 255), "violet"                  # an orbit other than I, II
SHADES = ((1.0, ""), (0.55, "dark "), (1.6, "light "), (0.35, "deep "), (2.2, "pale "))
MODE_COLORS = {"solar": (228, 26, 28), "orbital": (55, 126, 184)}   # campaigns: red, blue
MODE_COLOR_WORDS = {"solar": "red", "orbital": "blue"}
# a campaign's momentum axis (docs/model.md §14): its second value a darker shade of the mode's
# colour, dashed in the PNG; days to capacity over one cycle of φ (60 days, the secular model's
# horizon; a managed orbital run: thousands, or inf) drawn at it, so the unmanaged 5–15 stay readable
DAYS_SHOWN_MAX = 60.0

WINDOW_PX = 1800          # the window the layouts are drawn for (the screenshot tool's, a laptop's)
PX_PER_CHAR = 6.5         # the viewer's title font, measured on its screenshots
TITLE_CHROME_PX = 120     # a view's icon and its help / visibility / maximise buttons
TAB_CHARS = 26            # a tab name longer than this is cut in the tab bar


def _shade(rgb, f):
    if f <= 1.0:
        return tuple(int(round(c * f)) for c in rgb)
    k = 1.0 - 1.0 / f                       # towards white
    return tuple(int(round(c + (255 - c) * k)) for c in rgb)


def orbit_color(orbit: str, shade: int = 0) -> tuple[int, int, int]:
    """The colour of a run of ``orbit`` ('I', 'II'); ``shade`` k > 0 for the k-th further run of
    that orbit in the same view."""
    base = ORBIT_COLORS.get(orbit, OTHER_COLOR)
    return _shade(base, SHADES[shade % len(SHADES)][0])


def orbit_color_word(orbit: str, shade: int = 0) -> str:
    return SHADES[shade % len(SHADES)][1] + ORBIT_COLOR_WORDS.get(orbit, OTHER_WORD)


def shades_in_order(orbits) -> list[int]:
    """The shade of each run given the orbit of each, in order: 0 for the first run of its orbit,
    1 for the second, …"""
    seen: dict[str, int] = {}
    out = []
    for o in orbits:
        out.append(seen.get(o, 0))
        seen[o] = seen.get(o, 0) + 1
    return out


def mode_color(mode: str) -> tuple[int, int, int]:
    return MODE_COLORS.get(mode, OTHER_COLOR)


def mpl_color(rgb) -> tuple[float, float, float]:
    """The same colour for matplotlib (0–1 floats)."""
    return tuple(c / 255 for c in rgb)


def title_chars(cell_px: float) -> int:
    """How many characters of a view title a cell ``cell_px`` wide shows uncut."""
    return max(0, int((cell_px - TITLE_CHROME_PX) / PX_PER_CHAR))
