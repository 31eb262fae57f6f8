"""Correlation (template) detector (SPEC §3.2.1, thesis eqs. 3.1-3.4), numpy/OpenCV only.

For each candidate quad of :func:`follower.perception.preprocess.find_quads`, the
perspective transform onto the template's square is computed, the frame warped (bilinear)
to the template's size, and the Pearson correlation with the template evaluated for the 4
rotations:

    mean  m = (1/N) sum a_i                                  (3.1)
    std   s = sqrt((1/N) sum (a_i - m)^2)                    (3.2)
    cov   c = (1/N) sum (a_i - m_a)(b_i - m_b)               (3.3)
    r     = c / (s_a s_b)                                    (3.4)

The best rotation is kept if ``r >= threshold``. Works for any square template, also a
picture that is not a bit grid. For candidates smaller than ``template_px`` the template
is first reduced to the candidate's size and enlarged again, so that it carries the same
blur as the warped patch.

Small candidates (shortest side below ``fit_below_px``, 20 px: beyond ~2.2 m for a
0.10 m marker) are not judged by the warp score, which corner errors of a pixel ruin at
that size: the template's predicted appearance is fitted to the pixels with the corners
free (:func:`follower.perception.appearance.fit_corners`) and the same Pearson
correlation, between the pixels and the fitted prediction, must reach ``fit_threshold``.
"""


import time
from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from follower.perception.appearance import SmoothModel, fit_corners
from follower.perception.detection import Detection, DetectionResult
from follower.perception.preprocess import (
    PreprocessParams,
    find_quads,
    refine_quad,
    side_lengths,
    to_gray,
)


@dataclass(kw_only=True)
class CorrelationParams:
    """Correlation detector parameters.

    Attributes:
        threshold: minimum Pearson correlation to accept a candidate.
        template_px: side of the square the template and candidates are compared at [px].
        match_resolution: blur the template to each candidate's resolution.
        max_detections: keep at most this many (best first); 0 = all.
        preprocess: candidate-stage parameters.
        corner_fit: small candidates (shortest side below ``fit_below_px``) that the warp
            score rejects are scored in the image instead: the template's predicted
            appearance is fitted to the pixels with the corners free
            (:func:`follower.perception.appearance.fit_corners`, ``fit_iterations``
            Gauss-Newton steps), for the ``fit_rotations`` best rotations of the warp
            score of the ``fit_candidates`` best small candidates (the next rotation only
            if the previous one fails), and accepted if the fit's Pearson correlation is
            >= ``fit_threshold``; corners move at most ``fit_max_move_px`` (their contour
            corners are not refined first). Small candidates whose best warp score is below
            ``fit_min_score`` are not fitted.
        refine_margin: larger candidates' corners are refined (and the candidate
            rescored) only if their contour corners score at least ``threshold -
            refine_margin``; the others are dropped unrefined.
        fit_ring: the fit also covers a ring this wide (in sides) around the square,
            predicted white (the printed marker's quiet zone); 0 for a picture whose
            surround is unknown.
        max_image_side_px: the working resolution: a frame whose longer side exceeds this
            is first reduced to it (area averaging) and the corners mapped back, so a
            frame costs at most as much as one this size (~0.5 s for a textured 1600 x 1200
            photo; a 6000 x 4000 photo took minutes at full size). A marker must then be
            about 20 px wide at the working resolution (``fit_below_px``); 0 = full size.
    """

    threshold: float = 0.8
    template_px: int = 24
    match_resolution: bool = True
    max_detections: int = 0
    preprocess: PreprocessParams = field(default_factory=PreprocessParams)
    corner_fit: bool = True
    fit_below_px: float = 20.0
    fit_candidates: int = 2
    fit_rotations: int = 2
    fit_iterations: int = 3
    fit_ring: float = 0.15
    fit_threshold: float = 0.85
    fit_max_move_px: float = 2.0
    fit_min_score: float = 0.3
    refine_margin: float = 0.2
    max_image_side_px: int = 1600

    def validate(self) -> None:
        """Raises ValueError naming the field. Ranges: ``threshold``, ``fit_threshold``,
        ``fit_min_score`` [-1, 1], ``template_px`` 4-256, ``max_detections`` 0-1000,
        ``fit_below_px`` [0, 1000], ``fit_candidates`` and ``fit_iterations`` 0-100,
        ``fit_rotations`` 1-4, ``fit_ring`` [0, 1], ``fit_max_move_px`` [0, 100],
        ``refine_margin`` [0, 2], ``max_image_side_px`` 0 or 64-8192."""
        from follower.ranges import Range, check_ranges

        check_ranges(self, "CorrelationParams", {
            "threshold": Range(-1.0, 1.0), "template_px": Range(4, 256, integer=True),
            "max_detections": Range(0, 1000, integer=True), "fit_below_px": Range(0.0, 1000.0),
            "fit_candidates": Range(0, 100, integer=True),
            "fit_rotations": Range(1, 4, integer=True),
            "fit_iterations": Range(0, 100, integer=True), "fit_ring": Range(0.0, 1.0),
            "fit_threshold": Range(-1.0, 1.0), "fit_max_move_px": Range(0.0, 100.0),
            "fit_min_score": Range(-1.0, 1.0), "refine_margin": Range(0.0, 2.0),
            "max_image_side_px": Range(0, 8192, integer=True),
        })
        if 0 < self.max_image_side_px < 64:
            raise ValueError("CorrelationParams.max_image_side_px must be 0 (full size) or "
                             f">= 64, got {self.max_image_side_px}")
        if not -1.0 <= self.threshold <= 1.0:
            raise ValueError(f"CorrelationParams.threshold must be in [-1, 1], "
                             f"got {self.threshold}")
        if int(self.template_px) != self.template_px or self.template_px < 4:
            raise ValueError("CorrelationParams.template_px must be an integer >= 4, "
                             f"got {self.template_px}")
        self.preprocess.validate()


def pearson(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson correlation of two equal-size images (eqs. 3.1-3.4); 0 if one is constant."""
    a = np.asarray(a, dtype=np.float64).ravel()
    b = np.asarray(b, dtype=np.float64).ravel()
    if a.shape != b.shape:
        raise ValueError(f"pearson: shapes differ {a.shape} vs {b.shape}")
    ma, mb = a.mean(), b.mean()                       # (3.1)
    sa = np.sqrt(np.mean((a - ma) ** 2))              # (3.2)
    sb = np.sqrt(np.mean((b - mb) ** 2))
    if sa <= 1e-12 or sb <= 1e-12:
        return 0.0
    cov = np.mean((a - ma) * (b - mb))                # (3.3)
    return float(cov / (sa * sb))                     # (3.4)


def warp_quad(gray: np.ndarray, quad: np.ndarray, size: int) -> np.ndarray:
    """The quad's inside warped onto a ``size`` x ``size`` square (corner 0 -> top-left).

    Corners map to the outer pixel edges (-0.5 and size - 0.5), bilinear sampling.
    """
    dst = np.array([[-0.5, -0.5], [size - 0.5, -0.5], [size - 0.5, size - 0.5],
                    [-0.5, size - 0.5]], np.float32)
    H = cv2.getPerspectiveTransform(np.asarray(quad, np.float32), dst)
    return cv2.warpPerspective(gray, H, (size, size), flags=cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_REPLICATE)


def rotation_matrix(template: np.ndarray) -> np.ndarray:
    """(4, N) rows ``rot90(template, -k)``, centred and scaled so that
    ``rows @ patch.ravel() / (N std(patch))`` is the Pearson correlation of
    ``rot90(patch, k)`` with the template (rotating the patch by k = rotating the template
    back by k)."""
    t = np.asarray(template, np.float64)
    rows = np.stack([np.rot90(t, -k).ravel() for k in range(4)])
    rows -= rows.mean(axis=1, keepdims=True)
    sb = np.sqrt(np.mean(rows[0] * rows[0]))
    return rows / sb if sb > 1e-12 else np.zeros_like(rows)


def rotation_scores(patch: np.ndarray, template: np.ndarray,
                    rows: np.ndarray | None = None) -> np.ndarray:
    """(4,) Pearson correlations (eqs. 3.1-3.4) of ``rot90(patch, k)``, k = 0..3, with the
    template, in one matrix product (equal to :func:`pearson` of each rotation).

    ``rows`` is :func:`rotation_matrix` of the template, if precomputed.
    """
    a = np.asarray(patch, np.float64).ravel()
    if a.size != np.asarray(template).size:
        raise ValueError(f"rotation_scores: sizes differ {np.shape(patch)} vs "
                         f"{np.shape(template)}")
    rows = rotation_matrix(template) if rows is None else rows
    sa = float(np.std(a))  # rotating a patch does not change its mean or spread
    if sa <= 1e-12:
        return np.zeros(4)
    return rows @ a / (a.size * sa)


class CorrelationDetector:
    """Finds a square template in a frame: ``detect(image) -> DetectionResult``.

    Args:
        template: the square template (the black square / picture without quiet zone),
            grey or BGR uint8.
        params: :class:`CorrelationParams`.
    """

    def __init__(self, template: np.ndarray, params: CorrelationParams | None = None):
        self.params = params or CorrelationParams()
        self.params.validate()
        template = to_gray(np.asarray(template))
        if template.shape[0] != template.shape[1]:
            raise ValueError(f"template must be square, got {template.shape[1]}x"
                             f"{template.shape[0]}")
        size = int(self.params.template_px)
        interp = cv2.INTER_AREA if template.shape[0] > size else cv2.INTER_LINEAR
        self.template = cv2.resize(template, (size, size), interpolation=interp)
        if float(self.template.std()) < 1e-6:
            raise ValueError("template has no contrast (constant image)")
        self._blurred: dict[int, np.ndarray] = {}
        self._rows_cache: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._unrefined = replace(self.params.preprocess, refine_corners=False)
        fine = cv2.resize(template, (48, 48), interpolation=cv2.INTER_AREA
                          if template.shape[0] > 48 else cv2.INTER_LINEAR)
        self._smooth = SmoothModel(fine.astype(np.float32), ring=self.params.fit_ring,
                                   outside=255.0)

    def _rows(self, template: np.ndarray) -> np.ndarray:
        """:func:`rotation_matrix` of one of this detector's (cached) templates."""
        key = id(template)
        if key not in self._rows_cache:
            self._rows_cache[key] = (template, rotation_matrix(template))
        return self._rows_cache[key][1]

    def template_at(self, side_px: float) -> np.ndarray:
        """The template as it looks at a candidate ``side_px`` wide (reduced and enlarged)."""
        size = int(self.params.template_px)
        side = int(round(side_px))
        if not self.params.match_resolution or side >= size:
            return self.template
        side = max(side, 3)
        if side not in self._blurred:
            small = cv2.resize(self.template, (side, side), interpolation=cv2.INTER_AREA)
            self._blurred[side] = cv2.resize(small, (size, size),
                                             interpolation=cv2.INTER_LINEAR)
        return self._blurred[side]

    def fit_candidate(self, gray: np.ndarray, quad: np.ndarray, scores) -> Detection | None:
        """The template's appearance fitted to a small candidate (corners free), in the
        ``fit_rotations`` best rotations of the warp ``scores``; a Detection or None."""
        best = None
        for k in np.argsort(scores)[::-1][: self.params.fit_rotations]:
            start = np.roll(np.asarray(quad, float), -int(k), axis=0)
            fitted, r = fit_corners(gray, start, self._smooth,
                                    iterations=self.params.fit_iterations,
                                    max_move_px=self.params.fit_max_move_px)
            if r >= self.params.fit_threshold and (best is None or r > best.score):
                best = Detection(corners=fitted, marker_id=-1, score=float(r))
                break  # the best warp rotation fits: the others are not tried
        return best

    def detect(self, image: np.ndarray) -> DetectionResult:
        """Template matches in ``image`` (grey, BGR or RGBA), best first, with run time."""
        start = time.perf_counter()
        gray, scale_xy = self.working_image(to_gray(image))
        pre = self.params.preprocess
        fit = self.params.corner_fit
        # Corners are refined only for candidates whose contour corners already score
        # within ``refine_margin`` of the threshold (the board, clutter: never), and not
        # for small ones, whose corners are fitted below (they converge from the
        # contour's corners).
        quads = find_quads(gray, self._unrefined)
        size = int(self.params.template_px)
        detections = []
        small = []
        for quad in quads:
            side = float(np.min(side_lengths(quad)))
            template = self.template_at(side)
            rows = self._rows(template)
            scores = rotation_scores(warp_quad(gray, quad, size), template, rows)
            if fit and side < self.params.fit_below_px:
                if scores.max() >= self.params.fit_min_score:
                    small.append((float(scores.max()), quad, scores))
                continue
            if scores.max() < self.params.threshold - self.params.refine_margin:
                continue
            if pre.refine_corners:
                quad = refine_quad(gray, quad, pre)
                scores = rotation_scores(warp_quad(gray, quad, size), template, rows)
            k = int(np.argmax(scores))
            if scores[k] >= self.params.threshold:
                # rot90(patch, k)'s top-left is the patch's corner k.
                corners = np.roll(np.asarray(quad, float), -k, axis=0)
                detections.append(Detection(corners=corners, marker_id=-1,
                                            score=float(scores[k])))
        small.sort(key=lambda t: -t[0])
        for _, quad, scores in small[: self.params.fit_candidates]:
            found = self.fit_candidate(gray, quad, scores)
            if found is not None:
                detections.append(found)
        detections.sort(key=lambda d: -d.score)
        if self.params.max_detections > 0:
            detections = detections[: self.params.max_detections]
        if scale_xy is not None:  # back to the frame's pixels (pixel centres at integers)
            detections = [replace(d, corners=(np.asarray(d.corners, float) + 0.5) / scale_xy
                                  - 0.5) for d in detections]
        return DetectionResult(detections=detections, time_s=time.perf_counter() - start)

    def working_image(self, gray: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """``gray`` reduced to the working resolution (``max_image_side_px``) and the
        (x, y) scale applied, or ``gray`` and None if it is small enough."""
        limit = int(self.params.max_image_side_px)
        height, width = gray.shape[:2]
        if limit <= 0 or max(height, width) <= limit:
            return gray, None
        factor = limit / max(height, width)
        size = (max(1, round(width * factor)), max(1, round(height * factor)))
        small = cv2.resize(gray, size, interpolation=cv2.INTER_AREA)
        return small, np.array([size[0] / width, size[1] / height])
