"""How the PSN is drawn: the top view (``/where/image``) as an RGB numpy image, and what it
shares with the RViz markers (each sensor's colour, the psn positions of the detections a
fused human replaced, label stacking), so both views say the same thing. numpy only.

The top view: each sensor is a white square with its name, its view a wedge in its colour;
kept humans are green boxes labelled with their global name, the redundant detections they
replaced yellow boxes tied to them by a line; below the map, a legend and a scale bar.
"""
from __future__ import annotations

import functools
from typing import Sequence

import numpy as np

from ..detections import FusedHuman
from ..tracking.global_tracker import name_number
from ..layout import Layout

BACKGROUND = (30, 30, 30)
GRID = (55, 55, 55)
SENSOR = (235, 235, 235)
KEPT = (40, 220, 60)
MERGED = (240, 210, 40)
LEGEND_TEXT = (200, 200, 200)
#: One colour per sensor (in layout order, repeating): its view and its name. None of them
#: green or yellow, which mean kept and merged people.
SENSOR_COLOURS = ((90, 150, 255), (235, 110, 235), (80, 215, 225), (255, 140, 100),
                  (170, 130, 255), (150, 200, 255))
BOX_M = 0.45   # box side on the floor, metres
SENSOR_M = 0.2   # side of a sensor's square, metres

# 5x7 glyphs, rows top to bottom, bit 4 = left column (the HD44780 character shapes). Only
# lower case: text is drawn lower-cased.
_GLYPHS = {
    " ": (0, 0, 0, 0, 0, 0, 0),
    "0": (14, 17, 19, 21, 25, 17, 14), "1": (4, 12, 4, 4, 4, 4, 14),
    "2": (14, 17, 1, 2, 4, 8, 31), "3": (31, 2, 4, 2, 1, 17, 14),
    "4": (2, 6, 10, 18, 31, 2, 2), "5": (31, 16, 30, 1, 1, 17, 14),
    "6": (6, 8, 16, 30, 17, 17, 14), "7": (31, 1, 2, 4, 8, 8, 8),
    "8": (14, 17, 17, 14, 17, 17, 14), "9": (14, 17, 17, 15, 1, 2, 12),
    "a": (0, 0, 14, 1, 15, 17, 15), "b": (16, 16, 22, 25, 17, 17, 30),
    "c": (0, 0, 14, 16, 16, 17, 14), "d": (1, 1, 13, 19, 17, 17, 15),
    "e": (0, 0, 14, 17, 31, 16, 14), "f": (6, 9, 8, 28, 8, 8, 8),
    "g": (0, 15, 17, 17, 15, 1, 14), "h": (16, 16, 22, 25, 17, 17, 17),
    "i": (4, 0, 12, 4, 4, 4, 14), "j": (2, 0, 6, 2, 2, 18, 12),
    "k": (16, 16, 18, 20, 24, 20, 18), "l": (12, 4, 4, 4, 4, 4, 14),
    "m": (0, 0, 26, 21, 21, 17, 17), "n": (0, 0, 22, 25, 17, 17, 17),
    "o": (0, 0, 14, 17, 17, 17, 14), "p": (0, 0, 30, 17, 30, 16, 16),
    "q": (0, 0, 13, 19, 15, 1, 1), "r": (0, 0, 22, 25, 16, 16, 16),
    "s": (0, 0, 14, 16, 14, 1, 30), "t": (8, 8, 28, 8, 8, 9, 6),
    "u": (0, 0, 17, 17, 17, 19, 13), "v": (0, 0, 17, 17, 17, 10, 4),
    "w": (0, 0, 17, 17, 21, 21, 10), "x": (0, 0, 17, 10, 4, 10, 17),
    "y": (0, 0, 17, 17, 15, 1, 14), "z": (0, 0, 31, 2, 4, 8, 31),
    ".": (0, 0, 0, 0, 0, 12, 12), ":": (0, 12, 12, 0, 12, 12, 0),
    "/": (0, 1, 2, 4, 8, 16, 0), "-": (0, 0, 0, 31, 0, 0, 0),
    "_": (0, 0, 0, 0, 0, 0, 31), "+": (0, 4, 4, 31, 4, 4, 0),
    "(": (2, 4, 8, 8, 8, 4, 2), ")": (8, 4, 2, 2, 2, 4, 8),
    "?": (14, 17, 1, 2, 4, 0, 4),
}
GLYPH_ROWS, GLYPH_COLS = 7, 5


def sensor_colour(index: int) -> tuple[int, int, int]:
    """The colour of the layout's ``index``-th sensor (``layout.sensor_ids`` order)."""
    return SENSOR_COLOURS[index % len(SENSOR_COLOURS)]


def view_wedge(geo) -> list[np.ndarray]:
    """The two far corners (psn) of a sensor's horizontal view at its maximum depth."""
    far, tan = geo.depth_range[1], geo.tan_half_fov[0]
    return [geo.to_psn(np.array([side * tan * far, 0.0, far])) for side in (-1.0, 1.0)]


def floor_bounds(layout: Layout, margin_m: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) psn floor corners of what is drawn: every sensor and its whole view."""
    corners = []
    for geo in layout.geometries:
        corners.append(geo.position[:2])
        corners += [p[:2] for p in view_wedge(geo)]
    corners = np.array(corners)
    return corners.min(axis=0) - margin_m, corners.max(axis=0) + margin_m


def merged_positions(human: FusedHuman, layout: Layout) -> np.ndarray:
    """(n, 3) psn positions of the detections ``human`` replaced: each is in its own unit's
    optical frame (as received), mapped with that unit's calibration."""
    return np.array([layout.geometry(det.sensor).to_psn(np.array(det.position, dtype=float))
                     for det in human.merged], dtype=float).reshape(-1, 3)


def label_order(name: str) -> tuple:
    """Sort key of people for ``label_levels``: older global names first (they keep their
    place), unconfirmed people ("") last."""
    number = name_number(name)
    return (number is None, number or 0, name)


def label_levels(centres, half_widths, half_height: float, step: float,
                 gap: float = 0.0) -> list[int]:
    """How many ``step`` s to lift each label (0, 1, ...) so that no two overlap.

    Label ``i`` is a box around ``centres[i]`` lifted by ``level * step``: its last coordinate
    is the height, the others the horizontal place (one for an image, two for the floor,
    where any horizontal direction counts, so the rule holds from every viewpoint). Two
    labels overlap when they are closer than their half widths (plus ``gap``) horizontally
    and than a label's height (plus ``gap``) vertically. Labels are placed in the given
    order, each at the lowest free level: put the ones that should stay put first.
    """
    levels: list[int] = []
    if not len(half_widths):
        return levels
    centres = np.asarray(centres, dtype=float).reshape(len(half_widths), -1)
    half_widths = np.asarray(half_widths, dtype=float)
    # Which labels are close enough horizontally to clash, all pairs at once.
    apart = centres[:, None, :-1] - centres[None, :, :-1]
    near = (np.sqrt((apart * apart).sum(axis=-1))
            < half_widths[:, None] + half_widths[None, :] + gap)
    lifted = np.zeros(len(centres))          # the levels of the labels placed so far
    for i in range(len(centres)):
        heights, lifts = centres[:i, -1][near[i, :i]], lifted[:i][near[i, :i]]
        level = 0
        while np.any(np.abs(centres[i, -1] + level * step - heights - lifts * step)
                     < 2 * half_height + gap):
            level += 1
        levels.append(level)
        lifted[i] = level
    return levels


def text_size(text: str, scale: int) -> tuple[int, int]:
    """(rows, columns) of ``text`` drawn with ``draw_text`` at ``scale``."""
    return GLYPH_ROWS * scale, max(len(text) * (GLYPH_COLS + 1) - 1, 0) * scale


def draw_text(image: np.ndarray, text: str, row: int, col: int, colour,
              scale: int = 2, backdrop=None) -> None:
    """Draw ``text`` (lower-cased; unknown characters as ?) with its top left corner at
    (row, col); what falls outside ``image`` is left out. ``backdrop``: a colour to clear a
    margin of ``scale`` around the text with first, so lines under it do not cut through."""
    if backdrop is not None:
        rows, cols = text_size(text, scale)
        image[max(row - scale, 0):max(row + rows + scale, 0),
              max(col - scale, 0):max(col + cols + scale, 0)] = backdrop
    height, width = image.shape[:2]
    for k, char in enumerate(text.lower()):
        # One masked copy per character (a label is drawn for every person, 10 times a
        # second, in the fusion node's thread), not one per glyph pixel.
        mask = _glyph_mask(char, scale)
        c0 = col + (GLYPH_COLS + 1) * k * scale
        r_lo, r_hi = max(row, 0), min(row + mask.shape[0], height)
        c_lo, c_hi = max(c0, 0), min(c0 + mask.shape[1], width)
        if r_lo < r_hi and c_lo < c_hi:
            image[r_lo:r_hi, c_lo:c_hi][mask[r_lo - row:r_hi - row, c_lo - c0:c_hi - c0]] = colour


@functools.lru_cache(maxsize=512)
def _glyph_mask(char: str, scale: int) -> np.ndarray:
    """(GLYPH_ROWS * scale, GLYPH_COLS * scale) bool: the glyph's pixels, each scale x scale."""
    bits = _GLYPHS.get(char, _GLYPHS["?"])
    small = np.array([[bool(b & (16 >> c)) for c in range(GLYPH_COLS)] for b in bits])
    return np.repeat(np.repeat(small, scale, axis=0), scale, axis=1)


class TopView:
    """Maps psn floor points to pixels for one layout and draws frames of fused humans.

    The image is ``size`` (rows, columns): the map (``map_size``, psn x to the right, y up)
    and, below it, the legend with a scale bar. Text is ``font`` pixels per glyph pixel,
    from the width, so a 640-wide image still reads when shown at half size.
    """

    def __init__(self, layout: Layout, width: int = 640, margin_m: float = 0.5):
        self.layout = layout
        self.font = max(1, int(round(width / 220)))
        low, high = floor_bounds(layout, margin_m)
        for _ in range(4):    # sensor names are sized in pixels: widen the map to hold them
            self.scale = width / (high[0] - low[0])
            for sid, geo in zip(layout.sensor_ids, layout.geometries):
                rows, cols = text_size(sid, self.font)
                half = (np.array([cols, rows]) / 2 + self.font) / self.scale
                centre = self._sensor_label_centre(sid, geo)
                low, high = np.minimum(low, centre - half), np.maximum(high, centre + half)
        self.low = low
        self.scale = width / (high[0] - low[0])
        self.map_size = (int(np.ceil((high[1] - low[1]) * self.scale)), width)   # rows, cols
        self.scale_bar_m = self._scale_bar_m()
        self.line_rows = text_size("x", self.font)[0] + 6 * self.font
        self.legend = self._legend_items()
        legend_rows = self._place_legend(None)
        self.size = (self.map_size[0] + legend_rows, width)
        #: Each sensor's name box on the map: sensor id -> (row0, col0, row1, col1).
        self.sensor_labels: dict[str, tuple[int, int, int, int]] = {}
        self.base = self._background()

    def pixel(self, xy) -> tuple[int, int]:
        """(row, column) of a psn floor point; psn x to the right, y up the image."""
        u = (xy[0] - self.low[0]) * self.scale
        v = self.map_size[0] - 1 - (xy[1] - self.low[1]) * self.scale
        return int(round(v)), int(round(u))

    def _background(self) -> np.ndarray:
        image = np.empty((*self.size, 3), dtype=np.uint8)
        image[:] = BACKGROUND
        area = image[:self.map_size[0]]
        top = self.low + np.array(self.map_size[::-1]) / self.scale
        for x in np.arange(np.ceil(self.low[0]), top[0]):
            self._line(area, (x, self.low[1]), (x, top[1]), GRID)
        for y in np.arange(np.ceil(self.low[1]), top[1]):
            self._line(area, (self.low[0], y), (top[0], y), GRID)
        for k, (sid, geo) in enumerate(zip(self.layout.sensor_ids, self.layout.geometries)):
            left, right = view_wedge(geo)
            for a, b in ((geo.position, left), (geo.position, right), (left, right)):
                self._line(area, a[:2], b[:2], sensor_colour(k))
        for k, (sid, geo) in enumerate(zip(self.layout.sensor_ids, self.layout.geometries)):
            self._box(area, geo.position[:2], SENSOR_M, SENSOR, fill=True)
            row, col = self._sensor_label_corner(sid, geo)
            draw_text(area, sid, row, col, sensor_colour(k), self.font)
            rows, cols = text_size(sid, self.font)
            self.sensor_labels[sid] = (row, col, row + rows, col + cols)
        image[self.map_size[0], :] = GRID
        self._place_legend(image)
        return image

    def _sensor_label_centre(self, sid: str, geo) -> np.ndarray:
        """psn floor point at the centre of a sensor's name: just behind the sensor, away
        from its view (where people are), at the current scale."""
        rows, cols = text_size(sid, self.font)
        back = geo.position[:2] - geo.to_psn(np.array([0.0, 0.0, 1.0]))[:2]
        back /= max(np.linalg.norm(back), 1e-9)
        reach_px = 2 * self.font + abs(back[0]) * cols / 2 + abs(back[1]) * rows / 2
        return geo.position[:2] + back * (SENSOR_M / 2 + reach_px / self.scale)

    def _sensor_label_corner(self, sid: str, geo) -> tuple[int, int]:
        """Top left corner of a sensor's name, kept inside the map."""
        rows, cols = text_size(sid, self.font)
        row, col = self.pixel(self._sensor_label_centre(sid, geo))
        return (min(max(row - rows // 2, 0), self.map_size[0] - rows),
                min(max(col - cols // 2, 0), self.map_size[1] - cols))

    def _legend_items(self) -> list[tuple[str, object]]:
        """(text, swatch drawer) of each legend entry; a drawer fills a box of the image."""
        def box(colour, fill=False):
            def swatch(image, row, col, size):
                image[row:row + size, col:col + size] = colour
                if not fill:
                    inner = max(1, size // 8)
                    image[row + inner:row + size - inner, col + inner:col + size - inner] = \
                        BACKGROUND
            return swatch

        def view(image, row, col, size):
            for k in range(min(len(self.layout.sensor_ids), 4)):
                r = row + (k * size) // 4 + size // 8
                image[r:r + max(1, 2 * self.font // 3), col:col + size] = sensor_colour(k)

        return [("kept person (w07)", box(KEPT)),
                ("merged detection", box(MERGED)),
                ("sensor (name in its view colour)", box(SENSOR, fill=True)),
                ("its view at max depth", view),
                (f"{self.scale_bar_m:g} m", None)]

    def _scale_bar_m(self) -> float:
        """A round length (1, 2, 5 x 10^k m) drawn at least 30 glyph pixels long."""
        for exponent in range(-2, 4):
            for step in (1, 2, 5):
                metres = step * 10.0 ** exponent
                if metres * self.scale >= 30 * self.font:
                    return metres
        return 10000.0

    def _place_legend(self, image: np.ndarray | None) -> int:
        """Lay the legend out in lines below the map (drawn into ``image`` if given); its
        height in rows."""
        pad, size = 4 * self.font, text_size("x", self.font)[0] + 2 * self.font
        row, col = pad, pad
        for text, swatch in self.legend:
            bar = int(round(self.scale_bar_m * self.scale)) if swatch is None else size
            width = bar + 3 * self.font + text_size(text, self.font)[1]
            if col > pad and col + width > self.map_size[1] - pad:
                row, col = row + self.line_rows, pad
            if image is not None:
                top = self.map_size[0] + row
                if swatch is None:       # the scale bar: a bar with end ticks
                    mid = top + size // 2
                    image[mid:mid + self.font, col:col + bar] = LEGEND_TEXT
                    image[top:top + size, col:col + self.font] = LEGEND_TEXT
                    image[top:top + size, col + bar - self.font:col + bar] = LEGEND_TEXT
                else:
                    swatch(image, top, col, size)
                draw_text(image, text, top + self.font, col + bar + 3 * self.font,
                          LEGEND_TEXT, self.font)
            col += width + 6 * self.font
        return row + self.line_rows + pad

    def draw(self, humans: Sequence[FusedHuman]) -> np.ndarray:
        """The view with these humans, each labelled with their global name (w07), so one
        person keeps one label from frame to frame; unnamed ones (a track not confirmed yet)
        get none. Labels of people close together are stacked, not printed over each
        other."""
        image = self.base.copy()
        area = image[:self.map_size[0]]
        for human in humans:
            for psn in merged_positions(human, self.layout):
                self._line(area, psn[:2], human.position[:2], MERGED)
                self._box(area, psn[:2], BOX_M, MERGED)
        for human in humans:
            self._box(area, human.position[:2], BOX_M, KEPT)
        named = sorted((h for h in humans if h.name), key=lambda h: label_order(h.name))
        rows = text_size("w", self.font)[0]
        step = rows + 2 * self.font
        # A label sits just above its box; up the image is its height for label_levels.
        lift = int(BOX_M * self.scale / 2) + 2 * self.font + rows / 2
        centres = [(col, lift - row) for row, col in (self.pixel(h.position[:2]) for h in named)]
        widths = [text_size(h.name, self.font)[1] for h in named]
        levels = label_levels(centres, [w / 2 for w in widths], rows / 2, step, gap=self.font)
        for human, (col, height), width, level in zip(named, centres, widths, levels):
            top = int(round(-height - rows / 2 - level * step))
            draw_text(area, human.name, top, int(round(col - width / 2)), KEPT, self.font,
                      backdrop=BACKGROUND)
        return image

    def _line(self, image, a, b, colour) -> None:
        (r0, c0), (r1, c1) = self.pixel(a), self.pixel(b)
        steps = max(abs(r1 - r0), abs(c1 - c0), 1)
        rows = np.round(np.linspace(r0, r1, steps + 1)).astype(int)
        cols = np.round(np.linspace(c0, c1, steps + 1)).astype(int)
        keep = (rows >= 0) & (rows < image.shape[0]) & (cols >= 0) & (cols < image.shape[1])
        image[rows[keep], cols[keep]] = colour

    def _box(self, image, xy, side_m, colour, fill=False) -> None:
        row, col = self.pixel(xy)
        half = max(1, int(side_m * self.scale / 2))
        r0, r1 = max(row - half, 0), min(row + half, image.shape[0] - 1)
        c0, c1 = max(col - half, 0), min(col + half, image.shape[1] - 1)
        if r0 > r1 or c0 > c1:
            return
        if fill:
            image[r0:r1 + 1, c0:c1 + 1] = colour
            return
        for thickness in range(2):
            image[min(r0 + thickness, r1), c0:c1 + 1] = colour
            image[max(r1 - thickness, r0), c0:c1 + 1] = colour
            image[r0:r1 + 1, min(c0 + thickness, c1)] = colour
            image[r0:r1 + 1, max(c1 - thickness, c0)] = colour
