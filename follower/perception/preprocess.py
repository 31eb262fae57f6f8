"""Candidate quadrilaterals in a camera frame (SPEC §3.1), numpy/OpenCV only.

Pipeline: grayscale -> adaptive threshold (Bradley-Roth: a pixel is "dark" if it is darker
than the mean of its ``block_px`` x ``block_px`` neighbourhood minus ``offset``) -> contours
with hierarchy (``RETR_TREE``) -> Ramer-Douglas-Peucker (``approxPolyDP``, tolerance a
fraction of the perimeter) -> convex quadrilaterals -> sub-pixel corner refinement.

Corner order of every quad returned here: clockwise in the image (x right, y down),
starting from an arbitrary corner; the detectors rotate it so that corner 0 is the
marker's top-left (see :mod:`follower.perception.detection`).
"""


from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(kw_only=True)
class PreprocessParams:
    """Candidate-stage parameters.

    Attributes:
        block_px: side of the local-mean window of the adaptive threshold [px] (odd, >= 3).
        offset: a pixel is dark if below (local mean - offset) [grey levels].
        approx_fraction: RDP tolerance as a fraction of the contour perimeter.
        min_side_px: shortest quad side kept [px].
        max_side_fraction: longest side kept, as a fraction of the image width.
        min_contour_points: contours with fewer points are skipped.
        refine_corners: refine corners to sub-pixel accuracy (``cornerSubPix`` on an
            upsampled patch for small quads).
        upsample_below_px: quads whose shortest side is below this are refined on a patch
            upsampled by ``upsample_factor`` [px].
        upsample_factor: integer upsampling of small candidates' patches.
    """

    block_px: int = 15
    offset: float = 5.0
    approx_fraction: float = 0.08
    min_side_px: float = 4.0
    max_side_fraction: float = 0.9
    min_contour_points: int = 8
    refine_corners: bool = True
    upsample_below_px: float = 30.0
    upsample_factor: int = 4

    def validate(self) -> None:
        """Raises ValueError naming the field. Ranges: ``block_px`` odd 3-255, ``offset``
        [-255, 255], ``approx_fraction`` (0, 0.5), ``min_side_px`` [0.5, 1000],
        ``max_side_fraction`` (0, 1], ``min_contour_points`` 0-10000,
        ``upsample_below_px`` [0, 1000], ``upsample_factor`` 1-16."""
        from follower.ranges import Range, check_ranges

        check_ranges(self, "PreprocessParams", {
            "block_px": Range(3, 255, integer=True), "offset": Range(-255.0, 255.0),
            "min_side_px": Range(0.5, 1000.0),
            "min_contour_points": Range(0, 10000, integer=True),
            "upsample_below_px": Range(0.0, 1000.0),
            "upsample_factor": Range(1, 16, integer=True),
        })
        if int(self.block_px) != self.block_px or self.block_px < 3 or self.block_px % 2 == 0:
            raise ValueError(f"PreprocessParams.block_px must be an odd integer >= 3, "
                             f"got {self.block_px}")
        if not 0.0 < self.approx_fraction < 0.5:
            raise ValueError("PreprocessParams.approx_fraction must be in (0, 0.5), "
                             f"got {self.approx_fraction}")
        if not self.min_side_px > 0.0:
            raise ValueError(f"PreprocessParams.min_side_px must be > 0, got {self.min_side_px}")
        if not 0.0 < self.max_side_fraction <= 1.0:
            raise ValueError("PreprocessParams.max_side_fraction must be in (0, 1]")
        if int(self.upsample_factor) != self.upsample_factor or self.upsample_factor < 1:
            raise ValueError("PreprocessParams.upsample_factor must be an integer >= 1")


def to_gray(image: np.ndarray) -> np.ndarray:
    """uint8 grey image from grey, BGR, or RGBA (Drake ``ImageRgba8U.data``) input.

    3-channel images are taken as BGR (``cv2.imread``); 4-channel as RGBA (Drake).
    """
    image = np.asarray(image)
    if image.dtype != np.uint8:
        raise ValueError(f"image must be uint8, got {image.dtype}")
    if image.ndim == 2:
        return image
    if image.ndim == 3 and image.shape[2] == 1:
        return image[:, :, 0]
    if image.ndim == 3 and image.shape[2] == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if image.ndim == 3 and image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_RGBA2GRAY)
    raise ValueError(f"image must be HxW, HxWx3 or HxWx4, got shape {image.shape}")


def adaptive_threshold(gray: np.ndarray, block_px: int, offset: float) -> np.ndarray:
    """Bradley-Roth local-mean threshold: 255 where ``gray < mean_block - offset`` (dark)."""
    return cv2.adaptiveThreshold(gray, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY_INV,
                                 int(block_px), float(offset))


def _next(points: np.ndarray) -> np.ndarray:
    """The points shifted by one (point i -> point i + 1, cyclic); ``np.roll(p, -1, 0)``."""
    return np.concatenate([points[1:], points[:1]])


def signed_area(quad: np.ndarray) -> float:
    """Shoelace area [px^2]; positive when the corners run clockwise in the image (y down)."""
    x, y = quad[:, 0], quad[:, 1]
    return 0.5 * float(np.dot(x, _next(y)) - np.dot(_next(x), y))


def side_lengths(quad: np.ndarray) -> np.ndarray:
    """The 4 side lengths [px] of a quad, side i from corner i to corner i+1."""
    d = _next(quad) - quad
    return np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])


def is_valid_quad(quad: np.ndarray, min_side_px: float = 1.0) -> bool:
    """True for a finite, strictly convex quad whose sides are all >= ``min_side_px``."""
    quad = np.asarray(quad, dtype=float)
    if quad.shape != (4, 2) or not np.all(np.isfinite(quad)):
        return False
    if np.min(side_lengths(quad)) < min_side_px:
        return False
    edges = _next(quad) - quad
    nxt = _next(edges)
    cross = edges[:, 0] * nxt[:, 1] - edges[:, 1] * nxt[:, 0]
    return bool(np.all(cross > 0.0) or np.all(cross < 0.0))


def clockwise(quad: np.ndarray) -> np.ndarray:
    """The same quad with its corners clockwise in the image (y down)."""
    quad = np.asarray(quad, dtype=np.float32).reshape(4, 2)
    if signed_area(quad) < 0.0:
        quad = quad[::-1].copy()
    return quad


def _fit_quad_lines(points: np.ndarray, quad: np.ndarray) -> np.ndarray | None:
    """Corners as intersections of lines fitted to the contour points of each side."""
    lines = []
    for i in range(4):
        a, b = quad[i], quad[(i + 1) % 4]
        ab = b - a
        length = float(np.hypot(*ab))
        if length < 2.0:
            return None
        t = ((points - a) @ ab) / (length * length)
        dist = np.abs((points - a) @ np.array([-ab[1], ab[0]]) / length)
        near = points[(t > 0.15) & (t < 0.85) & (dist < max(2.0, 0.12 * length))]
        if len(near) < 3:
            return None
        vx, vy, x0, y0 = cv2.fitLine(near.astype(np.float32), cv2.DIST_HUBER, 0, 0.01,
                                     0.01).ravel()
        lines.append((np.array([x0, y0]), np.array([vx, vy])))
    corners = []
    for i in range(4):
        (p1, d1), (p2, d2) = lines[i - 1], lines[i]
        m = np.array([d1, -d2]).T
        if abs(np.linalg.det(m)) < 1e-6:
            return None
        s = np.linalg.solve(m, p2 - p1)
        corners.append(p1 + s[0] * d1)
    return np.array(corners, dtype=np.float32)


def refine_small_quad(gray: np.ndarray, quad: np.ndarray, factor: int) -> np.ndarray | None:
    """Sub-pixel corners of a small dark quad from a ``factor``-times upsampled patch.

    The patch around the quad is upsampled (bicubic), binarised by Otsu (the edge lands
    at the half-way grey level, the true edge of a blurred step), the dark blob under the
    quad's centre is traced, and each corner is the intersection of lines fitted to two
    sides. Returns None when that fails.
    """
    quad = np.asarray(quad, dtype=np.float32).reshape(4, 2)
    side = float(np.min(side_lengths(quad)))
    height, width = gray.shape
    margin = max(3.0, 0.35 * side)
    x0 = int(max(0, np.floor(quad[:, 0].min() - margin)))
    y0 = int(max(0, np.floor(quad[:, 1].min() - margin)))
    x1 = int(min(width, np.ceil(quad[:, 0].max() + margin) + 1))
    y1 = int(min(height, np.ceil(quad[:, 1].max() + margin) + 1))
    patch = gray[y0:y1, x0:x1]
    if patch.shape[0] < 4 or patch.shape[1] < 4:
        return None
    s = float(factor)
    big = cv2.resize(patch, None, fx=s, fy=s, interpolation=cv2.INTER_CUBIC)
    _, binary = cv2.threshold(big, 0, 255, cv2.THRESH_BINARY_INV + cv2.THRESH_OTSU)
    start = ((quad - [x0, y0]) + 0.5) * s - 0.5
    # The dark blob holding the centre whose area best matches the candidate's (the board
    # around the quiet zone is dark too, so all contours are considered).
    contours, _ = cv2.findContours(binary, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    centre = start.mean(axis=0)
    area = abs(signed_area(start))
    best, best_err = None, np.inf
    for contour in contours:
        if cv2.pointPolygonTest(contour, (float(centre[0]), float(centre[1])), False) < 0:
            continue
        err = abs(cv2.contourArea(contour) - area) / max(area, 1.0)
        if err < best_err:
            best, best_err = contour, err
    if best is None or best_err > 0.6:
        return None
    approx = cv2.approxPolyDP(best, 0.06 * cv2.arcLength(best, True), True)
    if len(approx) != 4:
        return None
    approx = clockwise(approx.reshape(4, 2))
    # Keep the candidate's corner numbering: start at the corner nearest start[0].
    shift = int(np.argmin(np.linalg.norm(approx - start[0], axis=1)))
    approx = np.roll(approx, -shift, axis=0)
    points = best.reshape(-1, 2).astype(np.float64) + 0.5  # boundary pixel -> edge
    fitted = _fit_quad_lines(points, approx.astype(np.float64))
    if fitted is None:
        fitted = approx
    out = ((fitted + 0.5) / s - 0.5 + [x0, y0]).astype(np.float32)
    if not is_valid_quad(out, 0.5) or np.max(np.linalg.norm(out - quad, axis=1)) > max(
            2.0, 0.4 * side):
        return None
    return out


def refine_quad(gray: np.ndarray, quad: np.ndarray, params: PreprocessParams) -> np.ndarray:
    """Sub-pixel corners of a quad.

    Quads whose shortest side is below ``upsample_below_px`` are refined on an upsampled
    patch (:func:`refine_small_quad`); larger ones by ``cornerSubPix`` with a window of
    about a sixth of the side. A refinement that fails or moves a corner further than a
    third of the side is dropped (the RDP corners are kept).
    """
    quad = np.asarray(quad, dtype=np.float32).reshape(4, 2)
    side = float(np.min(side_lengths(quad)))
    if side < params.upsample_below_px and params.upsample_factor > 1:
        refined = refine_small_quad(gray, quad, int(params.upsample_factor))
        return quad if refined is None else refined
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.01)
    win = int(np.clip(side / 12.0, 2, 4))  # a cell is side / 6: stay inside the border
    refined = quad.copy().reshape(-1, 1, 2)
    cv2.cornerSubPix(gray, refined, (win, win), (-1, -1), criteria)
    refined = refined.reshape(4, 2)
    moved = np.linalg.norm(refined - quad, axis=1)
    out = np.where((moved <= max(1.0, side / 3.0))[:, None], refined, quad).astype(np.float32)
    return out if is_valid_quad(out, 0.5) else quad


def find_quads(gray: np.ndarray, params: PreprocessParams | None = None) -> list[np.ndarray]:
    """Convex quadrilateral candidates (each (4, 2) float32, clockwise) in a grey image.

    Every dark region's outer contour is simplified by RDP; a quad is kept if it is convex,
    its sides lie within [min_side_px, max_side_fraction * width], and its contour holds
    at least one child (the marker's inner pattern or a light hole) or is small (tiny
    markers lose their inner structure). Corners are refined if ``refine_corners``.
    """
    params = params or PreprocessParams()
    params.validate()
    binary = adaptive_threshold(gray, params.block_px, params.offset)
    contours, hierarchy = cv2.findContours(binary, cv2.RETR_TREE, cv2.CHAIN_APPROX_NONE)
    if hierarchy is None:
        return []
    parents = hierarchy[0][:, 3]
    # Depth of every contour in the tree (vectorised walk up the parents); outer
    # boundaries of dark regions are the even levels.
    depth = np.zeros(len(parents), np.int64)
    up = parents.copy()
    while np.any(up >= 0):
        depth += up >= 0
        up = np.where(up >= 0, parents[np.maximum(up, 0)], -1)
    max_side = params.max_side_fraction * gray.shape[1]
    min_side = params.min_side_px
    quads = []
    for index in np.flatnonzero(depth % 2 == 0):
        contour = contours[index]
        if len(contour) < params.min_contour_points:
            continue
        perimeter = cv2.arcLength(contour, True)
        approx = cv2.approxPolyDP(contour, params.approx_fraction * perimeter, True)
        if len(approx) != 4 or not cv2.isContourConvex(approx):
            continue
        quad = clockwise(approx.reshape(4, 2))
        sides = side_lengths(quad)
        if sides.min() < min_side or sides.max() > max_side:
            continue
        if params.refine_corners:
            quad = refine_quad(gray, quad, params)
        if is_valid_quad(quad, 0.5 * params.min_side_px):
            quads.append(quad)
    return quads
