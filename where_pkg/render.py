"""A top view of the PSN in the style of the paper's figures, as an RGB numpy image.

Each sensor's field of view is drawn as a wedge; kept humans are green boxes with the number
of their global name, the redundant detections they replaced are yellow boxes. numpy only.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from .detections import FusedHuman
from .global_tracking import name_number
from .layout import Layout

BACKGROUND = (30, 30, 30)
GRID = (55, 55, 55)
VIEW = (70, 110, 170)
SENSOR = (235, 235, 235)
KEPT = (40, 220, 60)
MERGED = (240, 210, 40)
BOX_M = 0.45   # box side on the floor, metres

# 3x5 bitmaps of the digits, rows top to bottom, bit 2 = left column.
_DIGITS = {"0": (7, 5, 5, 5, 7), "1": (2, 6, 2, 2, 7), "2": (7, 1, 7, 4, 7),
           "3": (7, 1, 7, 1, 7), "4": (5, 5, 7, 1, 1), "5": (7, 4, 7, 1, 7),
           "6": (7, 4, 7, 5, 7), "7": (7, 1, 1, 1, 1), "8": (7, 5, 7, 5, 7),
           "9": (7, 5, 7, 1, 7)}


def view_wedge(geo) -> list[np.ndarray]:
    """The two far corners (psn) of a sensor's horizontal view at its maximum depth."""
    far, tan = geo.depth_range[1], geo.tan_half_fov[0]
    return [geo.to_psn(np.array([side * tan * far, 0.0, far])) for side in (-1.0, 1.0)]


class TopView:
    """Maps psn floor points to pixels for one layout and draws frames of fused humans."""

    def __init__(self, layout: Layout, width: int = 640, margin_m: float = 0.5):
        self.layout = layout
        corners = []
        for geo in layout.geometries:
            corners.append(geo.position[:2])
            corners += [p[:2] for p in view_wedge(geo)]
        corners = np.array(corners)
        self.low = corners.min(axis=0) - margin_m
        span = corners.max(axis=0) + margin_m - self.low
        self.scale = width / span[0]
        self.size = (int(np.ceil(span[1] * self.scale)), width)   # rows, columns
        self.base = self._background()

    def pixel(self, xy) -> tuple[int, int]:
        """(row, column) of a psn floor point; psn x to the right, y up the image."""
        u = (xy[0] - self.low[0]) * self.scale
        v = self.size[0] - 1 - (xy[1] - self.low[1]) * self.scale
        return int(round(v)), int(round(u))

    def _background(self) -> np.ndarray:
        image = np.empty((*self.size, 3), dtype=np.uint8)
        image[:] = BACKGROUND
        for x in np.arange(np.ceil(self.low[0]), self.low[0] + self.size[1] / self.scale):
            self._line(image, (x, self.low[1]), (x, self.low[1] + self.size[0] / self.scale),
                       GRID)
        for y in np.arange(np.ceil(self.low[1]), self.low[1] + self.size[0] / self.scale):
            self._line(image, (self.low[0], y), (self.low[0] + self.size[1] / self.scale, y),
                       GRID)
        for geo in self.layout.geometries:
            left, right = view_wedge(geo)
            for end in (left, right):
                self._line(image, geo.position[:2], end[:2], VIEW)
            self._line(image, left[:2], right[:2], VIEW)
            self._box(image, geo.position[:2], 0.2, SENSOR, fill=True)
        return image

    def draw(self, humans: Sequence[FusedHuman]) -> np.ndarray:
        """The view with these humans, each numbered with their global name's number (w07:
        7), so one person keeps one number from frame to frame; unnamed ones (a track not
        confirmed yet) get no number."""
        image = self.base.copy()
        for human in humans:
            for det in human.merged:
                psn = self.layout.geometry(det.sensor).to_psn(np.array(det.position))
                self._box(image, psn[:2], BOX_M, MERGED)
        for human in humans:
            self._box(image, human.position[:2], BOX_M, KEPT)
            number = name_number(human.name)
            if number is not None:
                row, col = self.pixel(human.position[:2])
                self._text(image, str(number), row - int(BOX_M * self.scale / 2) - 18, col - 4,
                           KEPT)
        return image

    def _line(self, image, a, b, colour) -> None:
        (r0, c0), (r1, c1) = self.pixel(a), self.pixel(b)
        steps = max(abs(r1 - r0), abs(c1 - c0), 1)
        rows = np.round(np.linspace(r0, r1, steps + 1)).astype(int)
        cols = np.round(np.linspace(c0, c1, steps + 1)).astype(int)
        keep = (rows >= 0) & (rows < self.size[0]) & (cols >= 0) & (cols < self.size[1])
        image[rows[keep], cols[keep]] = colour

    def _box(self, image, xy, side_m, colour, fill=False) -> None:
        row, col = self.pixel(xy)
        half = max(1, int(side_m * self.scale / 2))
        r0, r1 = max(row - half, 0), min(row + half, self.size[0] - 1)
        c0, c1 = max(col - half, 0), min(col + half, self.size[1] - 1)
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

    def _text(self, image, text, row, col, colour, scale=3) -> None:
        for k, char in enumerate(text):
            for r, bits in enumerate(_DIGITS.get(char, (0,) * 5)):
                for c in range(3):
                    if bits & (4 >> c):
                        r0, c0 = row + r * scale, col + (4 * k + c) * scale
                        if 0 <= r0 and r0 + scale <= self.size[0] and 0 <= c0 \
                                and c0 + scale <= self.size[1]:
                            image[r0:r0 + scale, c0:c0 + scale] = colour
