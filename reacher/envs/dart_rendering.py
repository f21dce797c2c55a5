"""Headless colour pixels of a DART world, drawn from its shape nodes through our own camera.

dartpy's viewer needs a display and its wheel cannot write images, so :class:`DartRenderer`
reads what DART knows of every visual shape node (world transform, shape type and size, colour)
and draws it with an orthographic camera that looks down on the arm's plane at 45°, like the
viewer in the thesis' screenshot. Under an orthographic projection a capsule's outline is exactly
a 2D capsule and a sphere's a disk, so each shape is drawn as an anti-aliased 2D shape with
Lambert shading from its surface normal, and a depth buffer keeps the nearest surface in front
(where the fingertip sits on the end of the second link, say); boxes are drawn face by face.
Shapes that cannot move (skeletons without degrees of freedom: the ground and the base) are drawn
once into a background; the others are drawn over it each frame, farthest first.

The view is cropped to the region of arm and target (a square around the disk of radius
``view_radius`` on the arm's plane) and drawn at the requested size directly. The target is
enlarged (``enlarge``), as the thesis did, so that it stays visible at 64×64.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import dartpy as dart
import numpy as np

ELEVATION = math.radians(45.0)
"""How steeply the camera looks down on the plane."""
LIGHT = np.array([-0.3, -0.5, 1.0]) / np.linalg.norm([-0.3, -0.5, 1.0])
"""Direction towards the light, in world coordinates."""
AMBIENT, DIFFUSE = 0.45, 0.55
CLEAR_COLOR = (1.0, 1.0, 1.0)
VIEW_RADIUS = 0.24
"""Half side of the cropped region on the arm's plane: the fingertip's reach 0.21, and a margin."""
TARGET_ENLARGEMENT = 3.0


@dataclass
class _Shape:
    node: dart.dynamics.ShapeNode
    kind: str  # "capsule", "sphere" or "box"
    color: np.ndarray
    size: np.ndarray  # capsule: (radius, height); sphere: (radius,); box: full extents (3,)


class DartRenderer:
    """Renders the visual shape nodes of ``world`` to ``(size, size, 3)`` uint8 frames.

    :param world: a ``dartpy.simulation.World``
    :param size: side of the frame in pixels
    :param view_radius: half side (metres) of the square region of the plane that is shown
    :param centre: (x, y, z) at the middle of the view
    :param enlarge: scale factors for the shapes of named body nodes (the thesis enlarged the target)
    """

    def __init__(self, world: dart.simulation.World, size: int = 64, view_radius: float = VIEW_RADIUS,
                 centre: tuple[float, float, float] = (0.0, 0.0, 0.01),
                 enlarge: dict[str, float] | None = None) -> None:
        self.size = size
        enlarge = {"target": TARGET_ENLARGEMENT} if enlarge is None else enlarge
        # camera basis: right, up (on the image) and forward (into the scene)
        self._right = np.array([1.0, 0.0, 0.0])
        self._forward = np.array([0.0, math.cos(ELEVATION), -math.sin(ELEVATION)])
        self._up = np.cross(self._right, self._forward)
        self._pixels_per_metre = size / (2.0 * view_radius)
        centre = np.asarray(centre, dtype=np.float64)
        self._origin = np.array([centre @ self._right - view_radius, centre @ self._up + view_radius])
        static, self._dynamic = [], []
        for s in range(world.getNumSkeletons()):
            skeleton = world.getSkeleton(s)
            for b in range(skeleton.getNumBodyNodes()):
                body = skeleton.getBodyNode(b)
                for k in range(body.getNumShapeNodes()):
                    shape = self._describe(body.getShapeNode(k), enlarge.get(body.getName(), 1.0))
                    if shape is not None:
                        (static if skeleton.getNumDofs() == 0 else self._dynamic).append(shape)
        self._background = np.empty((size, size, 3))
        self._background[:] = CLEAR_COLOR
        self._background_depth = np.full((size, size), np.inf)
        for shape in static:
            self._draw(self._background, self._background_depth, shape)

    @staticmethod
    def _describe(node: dart.dynamics.ShapeNode, scale: float) -> _Shape | None:
        if not node.hasVisualAspect() or node.getVisualAspect().isHidden():
            return None
        shape, color = node.getShape(), np.asarray(node.getVisualAspect().getRGB(), dtype=np.float64)
        if isinstance(shape, dart.dynamics.CapsuleShape):
            return _Shape(node, "capsule", color, np.array([shape.getRadius() * scale, shape.getHeight()]))
        if isinstance(shape, dart.dynamics.SphereShape):
            return _Shape(node, "sphere", color, np.array([shape.getRadius() * scale]))
        if isinstance(shape, dart.dynamics.EllipsoidShape):
            # the reacher's ellipsoids are spheres; an elongated one is drawn as its largest sphere
            return _Shape(node, "sphere", color, np.array([max(shape.getRadii()) * scale]))
        if isinstance(shape, dart.dynamics.BoxShape):
            return _Shape(node, "box", color, np.asarray(shape.getSize(), dtype=np.float64) * scale)
        raise ValueError(f"shape node {node.getName()!r} has a {type(shape).__name__}; "
                         f"DartRenderer draws capsules, spheres, ellipsoids and boxes")

    def project(self, points: np.ndarray) -> np.ndarray:
        """Continuous (row, col) pixel coordinates of world points (..., 3)."""
        points = np.asarray(points, dtype=np.float64)
        x = (points @ self._right - self._origin[0]) * self._pixels_per_metre
        y = (self._origin[1] - points @ self._up) * self._pixels_per_metre
        return np.stack([y, x], axis=-1)

    def render(self) -> np.ndarray:
        """The current frame, (size, size, 3) uint8."""
        image, depth = self._background.copy(), self._background_depth.copy()
        for shape in sorted(self._dynamic, key=lambda s: -self._depth(s)):
            self._draw(image, depth, shape)
        return (image * 255.0 + 0.5).astype(np.uint8)

    def _depth(self, shape: _Shape) -> float:
        return float(np.asarray(shape.node.getWorldTransform().translation()) @ self._forward)

    def _shade(self, normals: np.ndarray, color: np.ndarray) -> np.ndarray:
        return color * (AMBIENT + DIFFUSE * np.clip(normals @ LIGHT, 0.0, 1.0))[..., None]

    def _window(self, low: np.ndarray, high: np.ndarray) -> tuple[slice, slice] | None:
        """The pixel rows and columns that a shape with this (row, col) extent can touch."""
        r0, c0 = np.maximum(np.floor(low).astype(int) - 1, 0)
        r1, c1 = np.minimum(np.ceil(high).astype(int) + 1, self.size)
        if r0 >= r1 or c0 >= c1:
            return None
        return slice(r0, r1), slice(c0, c1)

    def _draw(self, image: np.ndarray, depth: np.ndarray, shape: _Shape) -> None:
        transform = shape.node.getWorldTransform().matrix()
        if shape.kind == "box":
            self._draw_box(image, depth, shape, transform)
            return
        radius = shape.size[0]
        if shape.kind == "capsule":
            half = transform[:3, 2] * shape.size[1] / 2  # a capsule's axis is its local z
            ends = np.stack([transform[:3, 3] - half, transform[:3, 3] + half])
        else:
            ends = np.stack([transform[:3, 3], transform[:3, 3]])
        a, b = self.project(ends)
        r_px = radius * self._pixels_per_metre
        window = self._window(np.minimum(a, b) - r_px, np.maximum(a, b) + r_px)
        if window is None:
            return
        rr, cc = np.mgrid[window].astype(np.float64) + 0.5
        # closest point of the projected axis, and the offset from it in units of the radius
        ab = b - a
        t = np.clip(((rr - a[0]) * ab[0] + (cc - a[1]) * ab[1]) / max(ab @ ab, 1e-12), 0.0, 1.0)
        dr, dc = rr - (a[0] + t * ab[0]), cc - (a[1] + t * ab[1])
        distance = np.sqrt(dr * dr + dc * dc)
        coverage = np.clip(r_px + 0.5 - distance, 0.0, 1.0)
        # surface normal: in the image plane along the offset, towards the camera for the rest
        er, ec = np.clip(dr / r_px, -1, 1), np.clip(dc / r_px, -1, 1)
        towards_camera = np.sqrt(np.clip(1.0 - er * er - ec * ec, 0.0, 1.0))
        normals = (ec[..., None] * self._right - er[..., None] * self._up - towards_camera[..., None] * self._forward)
        axis_depth = ends @ self._forward
        surface_depth = axis_depth[0] + t * (axis_depth[1] - axis_depth[0]) - radius * towards_camera
        self._composite(image[window], depth[window], self._shade(normals, shape.color), coverage, surface_depth)

    def _draw_box(self, image: np.ndarray, depth: np.ndarray, shape: _Shape, transform: np.ndarray) -> None:
        rotation, centre, half = transform[:3, :3], transform[:3, 3], shape.size / 2
        for axis in range(3):
            for sign in (-1.0, 1.0):
                normal = rotation[:, axis] * sign
                if normal @ self._forward >= 0:  # faces away from the camera
                    continue
                u, v = [rotation[:, k] * half[k] for k in range(3) if k != axis]
                face_centre = centre + normal * half[axis]
                corner3 = face_centre - u - v
                corner = self.project(corner3)
                e1, e2 = self.project(corner3 + 2 * u) - corner, self.project(corner3 + 2 * v) - corner
                depths = np.array([corner3, 2 * u, 2 * v]) @ self._forward
                self._draw_parallelogram(image, depth, corner, e1, e2, depths, self._shade(normal, shape.color))

    def _draw_parallelogram(self, image: np.ndarray, depth: np.ndarray, corner: np.ndarray, e1: np.ndarray,
                            e2: np.ndarray, depths: np.ndarray, color: np.ndarray) -> None:
        """A flat face: ``corner`` + u·``e1`` + v·``e2`` for u, v in [0, 1], depth linear in (u, v)."""
        area = e1[0] * e2[1] - e1[1] * e2[0]
        if abs(area) < 1e-9:  # seen edge-on
            return
        corners = np.stack([corner, corner + e1, corner + e2, corner + e1 + e2])
        window = self._window(corners.min(axis=0), corners.max(axis=0))
        if window is None:
            return
        rr, cc = np.mgrid[window].astype(np.float64) + 0.5
        pr, pc = rr - corner[0], cc - corner[1]
        # coordinates (u, v) in the parallelogram's own basis, and its heights in pixels
        u = (pr * e2[1] - pc * e2[0]) / area
        v = (pc * e1[0] - pr * e1[1]) / area
        h_u, h_v = abs(area) / np.linalg.norm(e2), abs(area) / np.linalg.norm(e1)
        inside = np.minimum(np.minimum(u, 1 - u) * h_u, np.minimum(v, 1 - v) * h_v)
        self._composite(image[window], depth[window], color, np.clip(inside + 0.5, 0.0, 1.0),
                        depths[0] + u * depths[1] + v * depths[2])

    @staticmethod
    def _composite(region: np.ndarray, region_depth: np.ndarray, color: np.ndarray, coverage: np.ndarray,
                   surface_depth: np.ndarray) -> None:
        """Paint ``color`` over ``region`` where the surface lies in front of what is there."""
        coverage = np.where(surface_depth < region_depth, coverage, 0.0)
        region += (color - region) * coverage[..., None]
        # anti-aliased fringes blend but do not hide what is drawn after them
        np.copyto(region_depth, surface_depth, where=coverage >= 0.5)
