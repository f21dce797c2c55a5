"""Pixels of the planar reacher: the matplotlib renderer (the thesis' own look) and a fast one.

Both draw the same scene on a black square that shows [-1, 1]²: the two arm segments as white
lines with round caps, white dots at the base and the elbow, the target as a grey five-pointed
star (matplotlib's ``"*"`` marker shape), and optionally a fixed pattern of white background dots
(the thesis' static noise). Sizes are given in pixels of the 64×64 observation and scale with the
image size.

:class:`FastRenderer` draws a whole batch of frames at once, on numpy or torch arrays (any torch
device). Each segment is drawn as an anti-aliased capsule, evaluated only in a small tile around
it; the dots and the star are stamped from coverage tables that are computed once from
matplotlib's own marker paths at 1/8-pixel offsets. Everything is composited *over* in the
same order as matplotlib, so the two renderers agree up to anti-aliasing details
(``tests/test_planar_rendering.py`` states the tolerance).
"""

from __future__ import annotations

import math
from typing import Any

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.markers import MarkerStyle
from matplotlib.patches import Circle, Polygon
from matplotlib.path import Path

from reacher.envs.kinematics import LINK_LENGTHS, forward_kinematics
from reacher.envs.task import array_module

if TYPE_CHECKING:
    import torch

BASE_SIZE = 64
"""Observation size; the sizes below are in pixels of an image of this size."""
LINE_WIDTH = 2.0
JOINT_DOT_DIAMETER = 4.0
TARGET_STAR_DIAMETER = 9.0
ARM_GRAY = 1.0
TARGET_GRAY = 0.7
NOISE_GRAY = 1.0
NOISE_DENSITY = 0.05
NOISE_SEED = 2017
"""The background pattern is drawn once from this seed, so it is the same on every frame."""
STAMP_OFFSETS = 8
"""Sub-pixel positions per axis at which the marker stamps are tabulated."""


def noise_pattern(size: int = BASE_SIZE) -> np.ndarray:
    """The fixed background pattern: a (size, size) float32 image with ``NOISE_GRAY`` dots."""
    rng = np.random.default_rng(NOISE_SEED)
    dots = (rng.random((BASE_SIZE, BASE_SIZE)) < NOISE_DENSITY).astype(np.float32) * NOISE_GRAY
    scale = size // BASE_SIZE
    if scale * BASE_SIZE != size:
        raise ValueError(f"image size {size} must be a multiple of {BASE_SIZE}")
    return np.kron(dots, np.ones((scale, scale), dtype=np.float32))


def _marker_path(marker: str) -> Path:
    style = MarkerStyle(marker)
    return style.get_path().transformed(style.get_transform())


class MatplotlibRenderer:
    """Draws frames with matplotlib's Agg backend, one at a time (the reference look)."""

    def __init__(self, size: int = BASE_SIZE, background_noise: bool = False) -> None:
        self.size = size
        scale = size / BASE_SIZE
        points_per_pixel = 72.0 / size  # the figure is one inch wide at dpi = size
        self.figure = Figure(figsize=(1, 1), dpi=size, facecolor="black")
        self.canvas = FigureCanvasAgg(self.figure)
        ax = self.figure.add_axes((0, 0, 1, 1))
        ax.set_axis_off()
        if background_noise:
            ax.imshow(noise_pattern(size), cmap="gray", vmin=0, vmax=1, extent=(-1, 1, -1, 1),
                      interpolation="nearest", zorder=0)
        ax.set_xlim(-1, 1)
        ax.set_ylim(-1, 1)
        ax.set_aspect("auto")
        # Dots and star are patches, not line markers: Agg snaps markers to whole pixels, patches
        # keep the sub-pixel position that the physical state has.
        gray = lambda g: (g, g, g)  # noqa: E731
        to_world = 2.0 / size
        (self._arm,) = ax.plot([], [], color=gray(ARM_GRAY), linewidth=LINE_WIDTH * scale * points_per_pixel,
                               solid_capstyle="round", solid_joinstyle="round", snap=False, zorder=1)
        self._joints = [Circle((0, 0), JOINT_DOT_DIAMETER * scale * to_world / 2, color=gray(ARM_GRAY), linewidth=0,
                               zorder=2)
                        for _ in range(2)]
        self._star = _marker_path("*").vertices * TARGET_STAR_DIAMETER * scale * to_world
        self._target = Polygon(self._star, closed=True, color=gray(TARGET_GRAY), linewidth=0, zorder=3)
        for patch in (*self._joints, self._target):
            ax.add_patch(patch)

    def render(self, angles: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Frames (N, size, size) uint8 for joint angles (N, 2) in radians and targets (N, 2)."""
        angles, target = np.asarray(angles, dtype=np.float64), np.asarray(target, dtype=np.float64)
        elbow, gripper = forward_kinematics(angles)
        frames = np.empty((len(angles), self.size, self.size), dtype=np.uint8)
        for i in range(len(angles)):
            self._arm.set_data([0.0, elbow[i, 0], gripper[i, 0]], [0.0, elbow[i, 1], gripper[i, 1]])
            self._joints[1].set_center((elbow[i, 0], elbow[i, 1]))
            self._target.set_xy(self._star + target[i])
            self.canvas.draw()
            frames[i] = np.asarray(self.canvas.buffer_rgba())[:, :, 0]
        return frames


def _stamp_table(path: Path, diameter: float, offsets: int = STAMP_OFFSETS,
                 supersample: int = 6) -> tuple[np.ndarray, int]:
    """Coverage of ``path`` (unit-diameter marker, scaled to ``diameter`` pixels) on a K×K tile.

    Returns ``(table, K)`` with ``table[qr, qc]`` the tile when the marker centre lies at
    ``(K // 2 + (qr + 0.5) / offsets, K // 2 + (qc + 0.5) / offsets)`` in tile pixel coordinates.
    """
    k = int(math.ceil(diameter)) + 2  # holds the marker wherever its centre lies in the middle pixel
    sub = (np.arange(supersample) + 0.5) / supersample
    # sample points (i + sub_r, j + sub_c) for every pixel (i, j) of the tile
    rows = (np.arange(k)[:, None] + sub[None, :]).reshape(-1)
    rr, cc = np.meshgrid(rows, rows, indexing="ij")
    table = np.empty((offsets, offsets, k, k), dtype=np.float32)
    for qr in range(offsets):
        for qc in range(offsets):
            centre_r = k // 2 + (qr + 0.5) / offsets
            centre_c = k // 2 + (qc + 0.5) / offsets
            # marker x is the column direction, marker y points up (rows point down)
            xy = np.stack([(cc - centre_c) / diameter, (centre_r - rr) / diameter], axis=-1).reshape(-1, 2)
            inside = path.contains_points(xy).reshape(k, supersample, k, supersample)
            table[qr, qc] = inside.mean(axis=(1, 3))
    return table, k


class FastRenderer:
    """Batched rasteriser of the planar reacher on numpy arrays or torch tensors on ``device``."""

    def __init__(self, size: int = BASE_SIZE, background_noise: bool = False,
                 device: str | torch.device | None = None) -> None:
        self.size = size
        if device is not None:
            import torch  # only with a device (see reacher.envs.planar)

            device = torch.device(device)
        self.device = device
        scale = size / BASE_SIZE
        self._pixels_per_unit = size / 2.0
        self._half_width = LINE_WIDTH * scale / 2.0
        # A segment is drawn in a strip: along its major axis (the one it advances most in) every
        # pixel of its extent, across it the pixels within `reach` of the line, which holds the
        # band (half width + 0.5 of anti-aliasing, times at most sqrt(2)) and the round caps.
        reach = 2.0 * (self._half_width + 0.5)
        self._margin = self._half_width + 1.0
        along = int(math.ceil(max(LINK_LENGTHS) * self._pixels_per_unit + 2 * self._margin)) + 1
        across = np.arange(-math.ceil(reach), math.ceil(reach) + 2)
        dot, self._dot_k = _stamp_table(_marker_path("o"), JOINT_DOT_DIAMETER * scale)
        star, self._star_k = _stamp_table(_marker_path("*"), TARGET_STAR_DIAMETER * scale)
        # Shapes are drawn on a canvas padded by `_pad` pixels on every side, wide enough for any
        # tile around the arm (reach 0.9) or a target inside [-1.1, 1.1]², so no index needs a
        # bounds check; the frame is cut out of the middle at the end.
        self._pad = int(math.ceil((0.1 * self._pixels_per_unit) + self._star_k))
        self._stride = size + 2 * self._pad
        noise = noise_pattern(size) if background_noise else np.zeros((size, size), np.float32)
        noise = np.pad(np.round(noise * 255), self._pad).reshape(-1)
        self._dot, self._star = self._asarray(dot), self._asarray(star)
        self._noise = self._asarray(noise, np.uint8)
        self._along = self._asarray(np.arange(along), np.float32)
        self._across = self._asarray(across, np.float32)

    def _asarray(self, array: np.ndarray, dtype: Any = np.float32) -> Any:
        if self.device is None:
            return np.asarray(array, dtype=dtype)
        import torch

        return torch.as_tensor(array, dtype=getattr(torch, np.dtype(dtype).name), device=self.device)

    def render(self, angles: Any, target: Any) -> Any:
        """Frames (N, size, size) uint8 for joint angles (N, 2) in radians and targets (N, 2)."""
        xp = array_module(angles)
        angles = xp.astype(angles, xp.float32)
        target = xp.astype(target, xp.float32)
        target = xp.clip(target, -1.1, 1.1)  # stays on the padded canvas; invisible either way
        n, s, pad, stride = angles.shape[0], self.size, self._pad, self._stride
        elbow, gripper = forward_kinematics(angles)
        base = xp.zeros_like(elbow)
        canvas = xp.reshape(xp.tile(self._noise, (n,)), (-1,))
        frame_start = xp.arange(n, dtype=xp.int64, **self._device_kw()) * (stride * stride)
        to_pixels = lambda p: (  # noqa: E731  world (x, y) -> continuous (row, col) on the canvas
            (1.0 - p[:, 1]) * self._pixels_per_unit + pad, (p[:, 0] + 1.0) * self._pixels_per_unit + pad)
        for start, end in ((base, elbow), (elbow, gripper)):
            self._draw_segment(xp, canvas, frame_start, to_pixels(start), to_pixels(end), ARM_GRAY)
        for centre in (base, elbow):
            self._draw_stamp(xp, canvas, frame_start, to_pixels(centre), self._dot, self._dot_k, ARM_GRAY)
        self._draw_stamp(xp, canvas, frame_start, to_pixels(target), self._star, self._star_k, TARGET_GRAY)
        return xp.reshape(canvas, (n, stride, stride))[:, pad : pad + s, pad : pad + s]

    def _device_kw(self) -> dict:
        return {} if self.device is None else {"device": self.device}

    def _composite(self, xp: Any, canvas: Any, frame_start: Any, rows: Any, cols: Any, coverage: Any,
                   gray: float) -> None:
        """Paint ``gray`` over the canvas at integer (rows, cols) (N, ...) with ``coverage``."""
        index = xp.reshape(rows * self._stride + cols + xp.reshape(frame_start, (-1,) + (1,) * (rows.ndim - 1)), (-1,))
        # the pixels of one shape are distinct, so this read-modify-write has no races
        old = xp.astype(canvas[index], xp.float32)
        canvas[index] = xp.astype(old + (gray * 255.0 - old) * xp.reshape(coverage, (-1,)) + 0.5, xp.uint8)

    def _draw_segment(self, xp: Any, canvas: Any, frame_start: Any, a: tuple, b: tuple, gray: float) -> None:
        """An anti-aliased capsule (round caps) of the line width from ``a`` to ``b``."""
        (ar, ac), (br, bc) = a, b
        dr, dc = br - ar, bc - ac
        flat = xp.abs(dc) >= xp.abs(dr)  # columns are the major axis
        a_major, a_minor = xp.where(flat, ac, ar), xp.where(flat, ar, ac)
        d_major, d_minor = xp.where(flat, dc, dr), xp.where(flat, dr, dc)
        slope = d_minor / xp.where(xp.abs(d_major) > 1e-6, d_major, 1.0)
        first = xp.floor(xp.minimum(a_major, a_major + d_major) - self._margin)
        major = first[:, None] + self._along[None, :]  # (N, M) pixel index along
        line = a_minor[:, None] + (major + 0.5 - a_major[:, None]) * slope[:, None]
        minor = xp.floor(line - 0.5)[:, :, None] + self._across[None, None, :]  # (N, M, K)
        major = xp.broadcast_to(major[:, :, None], minor.shape)
        rows, cols = xp.where(flat[:, None, None], minor, major), xp.where(flat[:, None, None], major, minor)
        pr, pc = rows + 0.5 - ar[:, None, None], cols + 0.5 - ac[:, None, None]
        dr, dc = dr[:, None, None], dc[:, None, None]
        t = xp.clip((pr * dr + pc * dc) / xp.maximum(dr * dr + dc * dc, 1e-12), 0.0, 1.0)
        distance = xp.sqrt((pr - t * dr) ** 2 + (pc - t * dc) ** 2)
        coverage = xp.clip(self._half_width + 0.5 - distance, 0.0, 1.0)
        self._composite(xp, canvas, frame_start, xp.astype(rows, xp.int64), xp.astype(cols, xp.int64), coverage, gray)

    def _draw_stamp(self, xp: Any, canvas: Any, frame_start: Any, centre: tuple, table: Any, k: int,
                    gray: float) -> None:
        """A marker stamped from its coverage table at the nearest 1/``STAMP_OFFSETS`` pixel."""
        cr, cc = centre
        fr, fc = xp.floor(cr), xp.floor(cc)
        qr = xp.astype(xp.clip(xp.floor((cr - fr) * STAMP_OFFSETS), 0, STAMP_OFFSETS - 1), xp.int64)
        qc = xp.astype(xp.clip(xp.floor((cc - fc) * STAMP_OFFSETS), 0, STAMP_OFFSETS - 1), xp.int64)
        coverage = table[qr, qc]  # (N, k, k)
        offsets = xp.arange(k, dtype=xp.int64, **self._device_kw()) - k // 2
        rows = xp.astype(fr, xp.int64)[:, None, None] + offsets[None, :, None]
        cols = xp.astype(fc, xp.int64)[:, None, None] + offsets[None, None, :]
        rows, cols = xp.broadcast_arrays(rows, cols)
        self._composite(xp, canvas, frame_start, rows, cols, coverage, gray)
