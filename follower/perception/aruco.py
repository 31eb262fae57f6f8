"""ArUco / AprilTag detector over ``cv2.aruco.ArucoDetector`` (SPEC §3.2.2), numpy/OpenCV only.

Two stages:

1. ``cv2.aruco.ArucoDetector`` on the full frame, with tuned parameters (sub-pixel corner
   refinement, a lower minimum perimeter).
2. Small markers (a 0.10 m marker is 9 px wide at 5 m: 1.5 px per cell) defeat OpenCV's
   own bit sampling. If the target was not found, OpenCV's rejected candidates below
   ``small_below_px`` are scored against the predicted appearance of every code in its 4
   rotations (:func:`follower.perception.appearance.score_codes`); for the
   ``fit_candidates`` best, the ``fit_ids`` best codes each get their corners fitted
   (:func:`follower.perception.appearance.fit_corners`) and the best fitted code is
   reported if its fit is >= ``min_fitted`` and leads the other fitted codes by
   ``min_fitted_margin`` (``corner_fit``, the default). Older alternatives, selectable:
   the same quick score with a corner polish by contour (``appearance_decoder``), or
   cell voting against the Otsu level and ``Dictionary.identify`` on the candidates of
   :func:`follower.perception.preprocess.find_quads` (both off).

Corners come out in the order of :mod:`follower.perception.detection` (OpenCV's).
"""


import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from follower.markers import aruco_dictionary
from follower.perception.appearance import SmoothModel, fit_corners, flat_codes, score_codes
from follower.perception.detection import Detection, DetectionResult
from follower.perception.preprocess import (
    PreprocessParams,
    clockwise,
    find_quads,
    refine_quad,
    refine_small_quad,
    side_lengths,
    to_gray,
)


def _default_small_preprocess() -> PreprocessParams:
    return PreprocessParams(block_px=11, offset=4.0, min_side_px=4.0, upsample_below_px=40.0)


@dataclass(kw_only=True)
class ArucoParams:
    """ArUco detector parameters.

    Attributes:
        dictionary: OpenCV dictionary name (``DICT_4X4_50``, ``DICT_APRILTAG_36h11``...).
        target_ids: ids that count as the target; empty = every id of the dictionary.
        opencv_defaults: use ``cv2.aruco.DetectorParameters()`` unchanged (the thesis's
            set-up) instead of the tuned values below.
        min_perimeter_rate: minimum marker perimeter as a fraction of the image size.
        corner_refinement: ``"subpix"``, ``"contour"``, ``"apriltag"`` or ``"none"``.
        small_markers: run the second stage for small markers.
        refine_corners: re-refine OpenCV's corners (upsampled edge fit below
            ``small.upsample_below_px``, else ``cornerSubPix``); OpenCV's sub-pixel corners
            sit about 0.5 px inside the black square on rendered frames.
        small_below_px: candidates whose shortest side is below this go to stage 2 [px].
        cell_px: pixels per cell of the warped grid in stage 2.
        min_cell_contrast: minimum grey-level difference of the brightest and darkest cell.
        max_border_errors_rate: fraction of border cells allowed to read white.
        error_correction_rate: fraction of the dictionary's correction bits used.
        small: candidate-stage parameters of stage 2.
        min_marker_distance_rate: OpenCV's ``minMarkerDistanceRate``: of two candidates
            closer than this (fraction of the perimeter) OpenCV keeps only the outer one.
            Its default 0.125 discards a small marker in favour of the outline of its own
            quiet zone (0.02 m around a 0.10 m square is 1.8 px at 5 m), so it is low here.
        appearance_decoder: stage 2 reads small codes by fitting predicted appearances
            (:mod:`follower.perception.appearance`) instead of cell voting.
        min_fit: minimum Pearson correlation of the best code's predicted appearance.
        min_fit_margin: minimum lead of the best id over the best other id.
        corner_fit: stage 2 fits the corners of the ``fit_candidates`` best small
            candidates for each of the ``fit_ids`` best codes of the quick appearance fit
            (Gauss-Newton, :func:`follower.perception.appearance.fit_corners`, with
            ``fit_iterations`` steps over the square and a ring of ``fit_ring`` sides of
            quiet zone) and keeps the best code if its fit is >= ``min_fitted`` and leads
            the other fitted codes by ``min_fitted_margin`` (overrides
            ``appearance_decoder``). A candidate whose fitted code stays below
            ``min_fitted - fit_give_up`` gets no further codes tried. Candidates with
            fewer than ``fit_min_cell_px`` pixels per cell (square root of the area over
            the cells per side) are not fitted.
        max_small_candidates: stage 2 scores at most this many small rejected candidates,
            those with the most contrast first (a frame full of clutter otherwise costs
            hundreds of milliseconds).
    """

    dictionary: str = "DICT_4X4_50"
    target_ids: list[int] = field(default_factory=list)
    opencv_defaults: bool = False
    min_perimeter_rate: float = 0.015
    corner_refinement: str = "subpix"
    small_markers: bool = True
    refine_corners: bool = True
    small_below_px: float = 24.0
    cell_px: int = 5
    min_cell_contrast: float = 40.0
    max_border_errors_rate: float = 0.2
    error_correction_rate: float = 0.6
    small: PreprocessParams = field(default_factory=_default_small_preprocess)
    min_marker_distance_rate: float = 0.05
    appearance_decoder: bool = True
    min_fit: float = 0.75
    min_fit_margin: float = 0.03
    corner_fit: bool = True
    fit_candidates: int = 2
    fit_ids: int = 3
    fit_iterations: int = 4
    fit_ring: float = 0.15
    min_fitted: float = 0.88
    min_fitted_margin: float = 0.025
    fit_give_up: float = 0.1
    fit_min_cell_px: float = 1.1
    max_small_candidates: int = 12

    def validate(self) -> None:
        """Raises ValueError naming the field. Ranges: ``min_perimeter_rate`` [1e-3, 4),
        ``small_below_px`` [0, 1000], ``cell_px`` 3-50, ``min_cell_contrast`` [0, 255],
        the rates [0, 1], ``min_fit`` and ``min_fitted`` [-1, 1], the margins and
        ``fit_give_up`` [0, 2], ``fit_candidates``, ``fit_ids``, ``fit_iterations`` 0-100,
        ``fit_ring`` [0, 1], ``fit_min_cell_px`` [0, 100], ``max_small_candidates`` 0-1000;
        ``small`` as :meth:`PreprocessParams.validate`."""
        from follower.ranges import Range, check_ranges

        aruco_dictionary(self.dictionary)  # raises naming the field
        check_ranges(self, "ArucoParams", {
            "min_perimeter_rate": Range(1e-3, 4.0),
            "small_below_px": Range(0.0, 1000.0), "cell_px": Range(3, 50, integer=True),
            "min_cell_contrast": Range(0.0, 255.0),
            "max_border_errors_rate": Range(0.0, 1.0),
            "error_correction_rate": Range(0.0, 1.0),
            "min_marker_distance_rate": Range(0.0, 1.0),
            "min_fit": Range(-1.0, 1.0), "min_fit_margin": Range(0.0, 2.0),
            "fit_candidates": Range(0, 100, integer=True),
            "fit_ids": Range(0, 100, integer=True),
            "fit_iterations": Range(0, 100, integer=True), "fit_ring": Range(0.0, 1.0),
            "min_fitted": Range(-1.0, 1.0), "min_fitted_margin": Range(0.0, 2.0),
            "fit_give_up": Range(0.0, 2.0), "fit_min_cell_px": Range(0.0, 100.0),
            "max_small_candidates": Range(0, 1000, integer=True),
        })
        if self.corner_refinement not in ("subpix", "contour", "apriltag", "none"):
            raise ValueError("ArucoParams.corner_refinement must be subpix, contour, apriltag "
                             f"or none, got {self.corner_refinement!r}")
        if not 0.0 < self.min_perimeter_rate < 4.0:
            raise ValueError("ArucoParams.min_perimeter_rate must be in (0, 4)")
        if int(self.cell_px) != self.cell_px or self.cell_px < 3:
            raise ValueError(f"ArucoParams.cell_px must be an integer >= 3, got {self.cell_px}")
        if not 0.0 <= self.error_correction_rate <= 1.0:
            raise ValueError("ArucoParams.error_correction_rate must be in [0, 1]")
        self.small.validate()


_REFINE = {"subpix": cv2.aruco.CORNER_REFINE_SUBPIX, "contour": cv2.aruco.CORNER_REFINE_CONTOUR,
           "apriltag": cv2.aruco.CORNER_REFINE_APRILTAG, "none": cv2.aruco.CORNER_REFINE_NONE}


class ArucoMarkerDetector:
    """Finds dictionary markers in a frame: ``detect(image) -> DetectionResult``."""

    def __init__(self, params: ArucoParams | None = None):
        self.params = params or ArucoParams()
        self.params.validate()
        self.dictionary = aruco_dictionary(self.params.dictionary)
        self.cells = int(self.dictionary.markerSize) + 2
        opencv = cv2.aruco.DetectorParameters()
        if not self.params.opencv_defaults:
            opencv.minMarkerPerimeterRate = float(self.params.min_perimeter_rate)
            opencv.cornerRefinementMethod = _REFINE[self.params.corner_refinement]
            opencv.cornerRefinementWinSize = 3
            opencv.relativeCornerRefinmentWinSize = 0.3
            opencv.minCornerDistanceRate = 0.03
            opencv.minDistanceToBorder = 1
            opencv.errorCorrectionRate = float(self.params.error_correction_rate)
            opencv.minMarkerDistanceRate = float(self.params.min_marker_distance_rate)
        self._grids = [cv2.aruco.generateImageMarker(self.dictionary, i, self.cells,
                                                     borderBits=1).astype(np.float32) / 255.0
                       for i in range(len(self.dictionary.bytesList))]
        self._smooth: dict[int, SmoothModel] = {}
        self._codes = flat_codes(self._code_models())
        self.detector = cv2.aruco.ArucoDetector(self.dictionary, opencv)

    def _code_models(self) -> np.ndarray:
        """(4 K, C, C) cell grids (0 black, 1 white) of every id, in the 4 rotations:
        row 4 i + k is ``rot90(grid_i, k)``, whose printed top-left is the quad's corner
        ``-k mod 4``."""
        grids = [cv2.aruco.generateImageMarker(self.dictionary, i, self.cells, borderBits=1)
                 for i in range(len(self.dictionary.bytesList))]
        return np.array([np.rot90(g, k) for g in grids for k in range(4)], np.float32) / 255.0

    def fit_quad(self, gray: np.ndarray, quad: np.ndarray):
        """``(Detection or None, r)``: the code whose predicted appearance fits the quad best."""
        r = score_codes(gray, quad, self._codes)
        j = int(np.argmax(r))
        marker_id, k = divmod(j, 4)
        others = np.delete(r, np.arange(4 * marker_id, 4 * marker_id + 4))
        margin = float(r[j] - (others.max() if others.size else -1.0))
        if r[j] < self.params.min_fit or margin < self.params.min_fit_margin:
            return None, float(r[j])
        corners = np.roll(np.asarray(quad, float), k, axis=0)
        return Detection(corners=corners, marker_id=int(marker_id), score=float(r[j])), float(
            r[j])

    def _smooth_model(self, marker_id: int) -> SmoothModel:
        if marker_id not in self._smooth:
            self._smooth[marker_id] = SmoothModel(self._grids[marker_id],
                                                  ring=self.params.fit_ring)
        return self._smooth[marker_id]

    def fit_ids(self, gray: np.ndarray, quad: np.ndarray, r0: np.ndarray | None = None):
        """``(Detection or None, r, margin)``: the few best codes of the quick fit each get
        their corners fitted (:func:`fit_corners`); the best fitted code wins if its fit is
        at least ``min_fitted`` and leads the other fitted codes by ``min_fitted_margin``."""
        p = self.params
        r0 = score_codes(gray, quad, self._codes) if r0 is None else r0
        tried = []
        for j in np.argsort(-r0):
            marker_id, k = divmod(int(j), 4)
            if marker_id in [t[0] for t in tried]:
                continue
            start = np.roll(np.asarray(quad, float), k, axis=0)  # printed top-left first
            fitted, r = fit_corners(gray, start, self._smooth_model(marker_id),
                                    iterations=p.fit_iterations)
            tried.append((marker_id, fitted, r))
            if len(tried) == p.fit_ids or r < p.min_fitted - p.fit_give_up:
                break  # codes that fit worse at first glance will not reach min_fitted
        tried.sort(key=lambda t: -t[2])
        marker_id, fitted, r = tried[0]
        margin = r - (tried[1][2] if len(tried) > 1 else 0.0)
        if r < p.min_fitted or margin < p.min_fitted_margin:
            return None, r, margin
        return Detection(corners=fitted, marker_id=marker_id, score=float(r)), r, margin

    def _small_candidates(self, gray, rejected, known, min_cell_px: float):
        """OpenCV's rejected quads that could be a small code, best code fit first.

        Returns ``[(best r, quad, r per code), ...]``: quads with at least ``min_cell_px``
        pixels per code cell (below ~1 px per cell random codes fit the noise), smaller than
        ``small_below_px``, and not on a marker already found (``known`` centres).
        """
        small = self.params.small_below_px
        shortlist = []
        for quad in rejected or ():
            quad = clockwise(np.asarray(quad, np.float32).reshape(4, 2))
            sides = side_lengths(quad)
            area = cv2.contourArea(quad)
            if area < (min_cell_px * self.cells) ** 2:
                continue
            if sides.min() >= small or sides.max() > 3.0 * small or area > small ** 2:
                continue
            if any(np.linalg.norm(quad.mean(axis=0) - c) < 3.0 for c in known):
                continue
            x, y, w, h = cv2.boundingRect(quad.astype(np.int32))
            patch = gray[max(y, 0):y + h + 1, max(x, 0):x + w + 1]
            contrast = float(np.ptp(patch)) if patch.size else 0.0
            shortlist.append((contrast, quad))
        # A code has black and white cells: score the highest-contrast candidates only.
        shortlist.sort(key=lambda item: -item[0])
        quads = []
        for _, quad in shortlist[: self.params.max_small_candidates]:
            r = score_codes(gray, quad, self._codes)
            quads.append((float(r.max()), quad, r))
        quads.sort(key=lambda t: -t[0])
        return quads

    def _small_stage_fitted(self, gray, rejected, known):
        """Stage 2: the best small candidates of OpenCV's rejected ones, corners fitted."""
        quads = self._small_candidates(gray, rejected, known, self.params.fit_min_cell_px)
        found = []
        for r0, quad, r in quads[: self.params.fit_candidates]:
            if r0 < 0.3:
                break
            best, _, _ = self.fit_ids(gray, quad, r)
            if self._keep(best, found, known):
                break
        return found

    def _small_stage_appearance(self, gray, rejected, known):
        """Stage 2 on OpenCV's rejected candidates: fit, refine the promising, refit."""
        found = []
        quads = self._small_candidates(gray, rejected, known, 1.2)
        for r0, quad, _ in quads[:3]:
            if r0 < 0.3:
                break
            refined = refine_small_quad(gray, quad, int(self.params.small.upsample_factor))
            best, best_r = self.fit_quad(gray, quad)
            if refined is not None:
                alt, alt_r = self.fit_quad(gray, refined)
                if alt is not None and (best is None or alt_r > best_r):
                    best = alt
            if self._keep(best, found, known):
                break
        return found

    def _keep(self, best, found: list, known: list) -> bool:
        """Adds a stage-2 detection not on a known marker; True if it is the target."""
        if best is None or any(np.linalg.norm(best.centre() - c) < 3.0 for c in known):
            return False
        found.append(best)
        known.append(best.centre())
        return self._is_target(best.marker_id)

    def _is_target(self, marker_id: int) -> bool:
        return not self.params.target_ids or marker_id in self.params.target_ids

    def decode_quad(self, gray: np.ndarray, quad: np.ndarray) -> Detection | None:
        """Reads the code inside a clockwise quad; a Detection with reordered corners or None."""
        p = self.params
        n, k = self.cells, int(p.cell_px)
        size = n * k
        dst = np.array([[-0.5, -0.5], [size - 0.5, -0.5], [size - 0.5, size - 0.5],
                        [-0.5, size - 0.5]], np.float32)
        H = cv2.getPerspectiveTransform(np.asarray(quad, np.float32), dst)
        warped = cv2.warpPerspective(gray, H, (size, size), flags=cv2.INTER_LINEAR,
                                     borderMode=cv2.BORDER_REPLICATE).astype(np.float32)
        inner = warped.reshape(n, k, n, k)[:, 1:k - 1, :, 1:k - 1]
        cells = inner.mean(axis=(1, 3))
        lo, hi = float(cells.min()), float(cells.max())
        if hi - lo < p.min_cell_contrast:
            return None
        level, _ = cv2.threshold(cells.astype(np.uint8), 0, 255,
                                 cv2.THRESH_BINARY + cv2.THRESH_OTSU)
        bits = (cells > level).astype(np.uint8)
        border = np.concatenate([bits[0], bits[-1], bits[1:-1, 0], bits[1:-1, -1]])
        if border.sum() > p.max_border_errors_rate * border.size:
            return None
        found, marker_id, rotation = self.dictionary.identify(bits[1:-1, 1:-1],
                                                              p.error_correction_rate)
        if not found:
            return None
        corners = np.roll(np.asarray(quad, float), int(rotation), axis=0)
        return Detection(corners=corners, marker_id=int(marker_id), score=1.0)

    def detect(self, image: np.ndarray) -> DetectionResult:
        """All markers of the dictionary in ``image`` (grey, BGR or RGBA), with run time."""
        start = time.perf_counter()
        gray = to_gray(image)
        corners, ids, rejected = self.detector.detectMarkers(gray)
        detections = []
        if ids is not None:
            for quad, marker_id in zip(corners, np.asarray(ids).ravel(), strict=True):
                quad = np.asarray(quad, np.float32).reshape(4, 2)
                if self.params.refine_corners:
                    quad = refine_quad(gray, quad, self.params.small)
                detections.append(Detection(corners=quad.astype(float),
                                            marker_id=int(marker_id), score=1.0))
        if self.params.small_markers and self.params.corner_fit and not any(
                self._is_target(d.marker_id) for d in detections):
            known = [d.centre() for d in detections]
            detections += self._small_stage_fitted(gray, rejected, known)
        elif self.params.small_markers and self.params.appearance_decoder and not any(
                self._is_target(d.marker_id) for d in detections):
            known = [d.centre() for d in detections]
            detections += self._small_stage_appearance(gray, rejected, known)
        elif self.params.small_markers and not any(self._is_target(d.marker_id)
                                                   for d in detections):
            known = [d.centre() for d in detections]
            for quad in find_quads(gray, self.params.small):
                if np.min(side_lengths(quad)) >= self.params.small_below_px:
                    continue
                centre = quad.mean(axis=0)
                if any(np.linalg.norm(centre - c) < 3.0 for c in known):
                    continue
                found = self.decode_quad(gray, quad)
                if found is not None:
                    detections.append(found)
                    known.append(found.centre())
        return DetectionResult(detections=detections, time_s=time.perf_counter() - start)

    def detect_targets(self, image: np.ndarray) -> DetectionResult:
        """Like :meth:`detect`, keeping only ``target_ids``."""
        result = self.detect(image)
        result.detections = [d for d in result.detections if self._is_target(d.marker_id)]
        return result
