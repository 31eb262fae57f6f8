"""Small markers: score a quad against predicted appearances (numpy/OpenCV only).

A marker 9 px wide (0.10 m at 5 m, 512 px, 60 deg) has 1.5 px per code cell; warping
such a patch to a larger square (what the large-marker paths do) smears cells and
corner errors of half a pixel decide the outcome. Here the comparison is made the other
way round, in the image: each model (a code's cell grid, or a template picture) is
mapped through the candidate's homography onto the image pixels, each pixel's predicted
value is the mean of the model over the pixel's footprint (``supersample`` x
``supersample`` point samples, which is also what an aliasing renderer or a camera's
pixel integration does), and the observed pixels are compared with the predictions by the
Pearson correlation of eqs. 3.1-3.4:

    p_k(x)  = (1 / s^2) sum_j  M_k(H^-1 (x + o_j))      predicted value of pixel x
    r_k     = cov(o, p_k) / (std(o) std(p_k))           over the pixels of the quad

The best model wins (maximum likelihood for Gaussian noise and an unknown gain and
offset). That quick score ranks candidates and codes; the corner error a 9 px contour
leaves (~1 px) is then absorbed by :func:`fit_corners`: a few Gauss-Newton steps on the
8 corner coordinates, a gain and an offset, against a smooth prediction (the model on a
fine canvas blurred by the pixel footprint, :class:`SmoothModel`, sampled bilinearly),
about 0.5 ms per fit. Fitting each of the few best codes and comparing the fitted
correlations separates the right code from its neighbours far better than the quick
score (0.93-0.97 against 0.80-0.91 at 4-5.5 m on the bench).

Unit square of a quad: corner 0 -> (0, 0), corner 1 -> (1, 0), corner 2 -> (1, 1),
corner 3 -> (0, 1) (u along the marker's top edge, v down its left edge).
"""


import cv2
import numpy as np

_UNIT = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]], np.float64)


def _offsets(supersample: int) -> np.ndarray:
    s = int(supersample)
    o = (np.arange(s) + 0.5) / s - 0.5
    ox, oy = np.meshgrid(o, o)
    return np.stack([ox.ravel(), oy.ravel()], axis=1)  # (s^2, 2) [px]


def quad_samples(quad: np.ndarray, shape: tuple[int, int], *, supersample: int = 3,
                 ring: float = 0.0):
    """Pixels of a quad and the unit-square coordinates of their sub-pixel samples.

    Args:
        quad: (4, 2) corners [px] (pixel centres at integers).
        shape: (height, width) of the image.
        supersample: samples per pixel along each axis.
        ring: also take pixels up to this far outside the square, in units of its side
            (their outside samples fall in [-ring, 0) or (1, 1 + ring]).

    Returns ``(ys, xs, uv)``: integer pixel rows and columns (n,), and (n, s^2, 2) unit
    coordinates; pixels whose every sample is inside ``[-ring, 1 + ring]^2`` are kept
    when ``ring > 0``, else pixels whose every sample is inside the square.
    """
    quad = np.asarray(quad, np.float64).reshape(4, 2)
    H = cv2.getPerspectiveTransform(quad.astype(np.float32), _UNIT.astype(np.float32))
    centre = quad.mean(axis=0)
    if centre @ H[2, :2] + H[2, 2] < 0.0:
        H = -H  # the homogeneous scale's sign: positive depth inside the quad
    pad = 1.0 + ring * float(np.max(np.linalg.norm(np.roll(quad, -1, 0) - quad, axis=1)))
    x0 = int(max(0, np.floor(quad[:, 0].min() - pad)))
    x1 = int(min(shape[1] - 1, np.ceil(quad[:, 0].max() + pad)))
    y0 = int(max(0, np.floor(quad[:, 1].min() - pad)))
    y1 = int(min(shape[0] - 1, np.ceil(quad[:, 1].max() + pad)))
    if x1 <= x0 or y1 <= y0:
        return np.zeros(0, int), np.zeros(0, int), np.zeros((0, 1, 2))
    ys, xs = np.mgrid[y0:y1 + 1, x0:x1 + 1]
    ys, xs = ys.ravel(), xs.ravel()
    offsets = _offsets(supersample)
    pts = np.stack([xs, ys], axis=1)[:, None, :] + offsets[None, :, :]  # (n, s2, 2)
    flat = pts.reshape(-1, 2)
    den = flat @ H[2, :2] + H[2, 2]
    with np.errstate(divide="ignore", invalid="ignore"):  # den <= 0: dropped by `keep`
        u = (flat @ H[0, :2] + H[0, 2]) / den
        v = (flat @ H[1, :2] + H[1, 2]) / den
    uv = np.stack([u, v], axis=1).reshape(pts.shape)
    lo, hi = -ring, 1.0 + ring
    keep = np.all((uv >= lo) & (uv < hi), axis=(1, 2)) & np.all(den.reshape(
        pts.shape[:2]) > 0.0, axis=1)
    return ys[keep], xs[keep], uv[keep]


def predict(models: np.ndarray, uv: np.ndarray, ring: float = 0.0,
            outside: float = 1.0) -> np.ndarray:
    """Predicted pixel values (K, n) of K models (K, S, S) at the samples ``uv`` (n, s2, 2).

    Each model covers the unit square with S x S cells (nearest-cell lookup); samples in
    the ring outside it read ``outside`` (the white quiet zone of a printed code).
    """
    models = np.asarray(models, np.float32)
    size = models.shape[-1]
    cells = np.floor(uv * size).astype(np.int64)
    inside = np.all((cells >= 0) & (cells < size), axis=2)
    cells = np.clip(cells, 0, size - 1)
    index = cells[..., 1] * size + cells[..., 0]  # (n, s2)
    flat = models.reshape(models.shape[0], -1)
    values = flat[:, index]  # (K, n, s2)
    if ring > 0.0 and not np.all(inside):
        values = np.where(inside[None], values, np.float32(outside))
    return values.mean(axis=2)


def pearson_rows(observed: np.ndarray, predicted: np.ndarray) -> np.ndarray:
    """Pearson correlation (eqs. 3.1-3.4) of ``observed`` (n,) with each row of (K, n)."""
    o = np.asarray(observed, np.float64)
    p = np.asarray(predicted, np.float64)
    o = o - o.mean()
    p = p - p.mean(axis=1, keepdims=True)
    so = np.sqrt(np.mean(o * o))
    sp = np.sqrt(np.mean(p * p, axis=1))
    cov = p @ o / o.size
    with np.errstate(divide="ignore", invalid="ignore"):
        r = cov / (so * sp)
    return np.where((sp > 1e-9) & (so > 1e-9), r, 0.0)


def score_models(gray: np.ndarray, quad: np.ndarray, models: np.ndarray, *,
                 supersample: int = 3, ring: float = 0.0, outside: float = 1.0,
                 min_pixels: int = 12) -> np.ndarray:
    """Pearson correlation of the quad's pixels with each of K models; (K,) (zeros if the
    quad covers fewer than ``min_pixels`` pixels)."""
    ys, xs, uv = quad_samples(quad, gray.shape, supersample=supersample, ring=ring)
    if ys.size < min_pixels:
        return np.zeros(len(models))
    observed = gray[ys, xs].astype(np.float64)
    return pearson_rows(observed, predict(models, uv, ring, outside))


def cell_coverage(uv: np.ndarray, cells: int) -> np.ndarray:
    """(n, cells^2 + 1) fraction of each pixel's samples in each cell of a cells x cells
    grid over the unit square (row-major); the last column is the fraction outside it."""
    n, s2, _ = uv.shape
    ij = np.floor(uv * cells).astype(np.int64)
    inside = np.all((ij >= 0) & (ij < cells), axis=2)
    index = np.where(inside, ij[..., 1] * cells + ij[..., 0], cells * cells)
    width = cells * cells + 1
    flat = (np.arange(n)[:, None] * width + index).ravel()
    return np.bincount(flat, minlength=n * width).reshape(n, width) / float(s2)


def flat_codes(codes: np.ndarray, outside: float = 1.0) -> np.ndarray:
    """(K, C^2 + 1) rows for :func:`score_codes`: the cells, then the ``outside`` value."""
    k, c = codes.shape[0], codes.shape[-1]
    return np.concatenate([np.asarray(codes, np.float64).reshape(k, c * c),
                           np.full((k, 1), float(outside))], axis=1)


def score_codes(gray: np.ndarray, quad: np.ndarray, codes: np.ndarray, *,
                supersample: int = 3, ring: float = 0.1, outside: float = 1.0,
                min_pixels: int = 12) -> np.ndarray:
    """Pearson correlation of the quad's pixels with K cell-grid codes (K, C, C) in 0..1
    (or their :func:`flat_codes` rows, precomputed).

    Same prediction as :func:`predict` (samples in the ring read ``outside``), computed
    as ``codes @ coverage^T`` (:func:`cell_coverage`), so K can be thousands.
    """
    ys, xs, uv = quad_samples(quad, gray.shape, supersample=supersample, ring=ring)
    if ys.size < min_pixels:
        return np.zeros(len(codes))
    flat = codes if codes.ndim == 2 else flat_codes(codes, outside)
    c = int(round(np.sqrt(flat.shape[1] - 1)))
    predicted = flat @ cell_coverage(uv, c).T
    return pearson_rows(gray[ys, xs].astype(np.float64), predicted)


class SmoothModel:
    """A model (S, S) on a fine canvas, for sub-pixel corner fitting by Gauss-Newton.

    The unit square plus a ring of ``ring`` (in units of the side) reading ``outside`` is
    drawn at ``px_per_unit`` canvas pixels per side (nearest model cell). For a candidate
    ``side_px`` wide, the canvas is blurred by a Gaussian of the pixel footprint (the box
    of width ``px_per_unit / side_px`` canvas pixels has sigma ``w / sqrt(12)``) plus
    ``blur_px`` image pixels of optics, so that bilinear samples at the pixel centres
    predict the observed pixels and are differentiable in the corners.
    """

    def __init__(self, model: np.ndarray, *, ring: float = 0.1, outside: float = 1.0,
                 px_per_unit: int = 48, blur_px: float = 0.35):
        model = np.asarray(model, np.float32)
        if model.ndim != 2 or model.shape[0] != model.shape[1]:
            raise ValueError(f"SmoothModel: model must be square (S, S), got {model.shape}")
        lo, scale = float(model.min()), float(model.max() - model.min())
        scale = scale if scale > 0 else 1.0
        self.model = (model - lo) / scale  # 0..1; ``outside`` is in the model's units
        self.outside = (float(outside) - lo) / scale
        self.ring = float(ring)
        self.ppu = int(px_per_unit)
        self.blur_px = float(blur_px)
        pad = int(round(self.ring * self.ppu))
        self.pad = pad
        core = cv2.resize(self.model, (self.ppu, self.ppu), interpolation=cv2.INTER_NEAREST)
        self.canvas = cv2.copyMakeBorder(core, pad, pad, pad, pad, cv2.BORDER_CONSTANT,
                                         value=self.outside)
        self._cache: dict[int, np.ndarray] = {}

    def at_scale(self, side_px: float):
        """(H, W, 3) float32 canvas blurred for a candidate ``side_px`` wide, with its
        derivatives per unit of u and v in channels 1 and 2 (cached per quarter pixel)."""
        key = int(round(4.0 * side_px))
        if key not in self._cache:
            per_px = self.ppu / max(side_px, 1.0)  # canvas px per image px
            sigma = per_px * np.sqrt(1.0 / 12.0 + self.blur_px ** 2)
            blurred = cv2.GaussianBlur(self.canvas, (0, 0), sigma, borderType=cv2.BORDER_REPLICATE)
            gv, gu = np.gradient(blurred)
            if len(self._cache) >= 256:
                self._cache.clear()
            self._cache[key] = np.dstack([blurred, gu * self.ppu, gv * self.ppu]).astype(
                np.float32)
        return self._cache[key]

    def to_canvas(self, uv: np.ndarray) -> np.ndarray:
        """Canvas pixel coordinates of unit-square points (n, 2)."""
        return (uv * self.ppu + self.pad - 0.5).astype(np.float32)


def _map_unit(H: np.ndarray, pts: np.ndarray) -> np.ndarray:
    den = pts @ H[2, :2] + H[2, 2]
    return np.stack([(pts @ H[0, :2] + H[0, 2]) / den, (pts @ H[1, :2] + H[1, 2]) / den],
                    axis=1)


def _homography(quad: np.ndarray) -> np.ndarray:
    return cv2.getPerspectiveTransform(np.asarray(quad, np.float32), _UNIT.astype(np.float32))


def fit_corners(gray: np.ndarray, quad: np.ndarray, model: SmoothModel, *,
                iterations: int = 4, max_move_px: float = 1.5, min_pixels: int = 12):
    """Gauss-Newton fit of the 8 corner coordinates, a gain and an offset to the pixels.

    Residual over a fixed set of pixels ``x`` (those inside the square and its ring at the
    starting corners):

        e(x) = o(x) - (a p(H_q^-1 x) + b),    p = the blurred model (:class:`SmoothModel`)

    with the Jacobian in the corners by the chain rule (model gradient, bilinear) times
    the numerical derivative of the unit coordinates in each corner coordinate (taken at
    the start: the corners move a fraction of a pixel). Damped steps
    (Levenberg-Marquardt), each kept only if it raises the fit; corners move at most
    ``max_move_px`` from the start. Returns ``(quad, r)``, ``r`` the Pearson correlation
    of the pixels with the fitted prediction (eqs. 3.1-3.4), or ``(quad, 0.0)`` if the
    quad covers fewer than ``min_pixels`` pixels.
    """
    start = np.asarray(quad, np.float64).reshape(4, 2)
    ring = model.ring
    H0 = _homography(start)
    d = _cyclic_next(start) - start
    side = float(np.mean(np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2)))
    pad = 1.0 + ring * side * 1.5
    h, w = gray.shape
    x0, x1 = int(max(0, np.floor(start[:, 0].min() - pad))), int(
        min(w - 1, np.ceil(start[:, 0].max() + pad)))
    y0, y1 = int(max(0, np.floor(start[:, 1].min() - pad))), int(
        min(h - 1, np.ceil(start[:, 1].max() + pad)))
    if x1 <= x0 or y1 <= y0:
        return start, 0.0
    ys, xs = np.mgrid[y0:y1 + 1, x0:x1 + 1]
    pts = np.stack([xs.ravel(), ys.ravel()], axis=1).astype(np.float64)
    den = pts @ H0[2, :2] + H0[2, 2]
    with np.errstate(divide="ignore", invalid="ignore"):  # a pixel on the horizon: not kept
        uv = np.stack([(pts @ H0[0, :2] + H0[0, 2]) / den,
                       (pts @ H0[1, :2] + H0[1, 2]) / den], axis=1)
    keep = np.all((uv >= -ring) & (uv <= 1.0 + ring), axis=1)
    if np.sign(den.mean()) != 0:
        keep &= np.sign(den) == np.sign(den[keep].mean() if keep.any() else 1.0)
    if int(keep.sum()) < min_pixels:
        return start, 0.0
    pts, uv = pts[keep], uv[keep]
    observed = gray[pts[:, 1].astype(np.int64), pts[:, 0].astype(np.int64)].astype(np.float64)
    o = observed - observed.mean()
    so = float(np.sqrt(o @ o))
    if so < 1e-9:
        return start, 0.0
    n = pts.shape[0]
    stack = model.at_scale(side)

    def sample(uv_):
        c = model.to_canvas(uv_)
        out = cv2.remap(stack, c[:, 0].reshape(1, -1), c[:, 1].reshape(1, -1),
                        cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        return out.reshape(n, 3).astype(np.float64)  # value, d/du, d/dv

    def corr(p):
        pc = p - p.mean()
        sp = float(np.sqrt(pc @ pc))
        return (float(pc @ o) / (sp * so) if sp > 1e-9 else 0.0), pc, sp

    eps = 1e-2
    duv_dq = np.empty((n, 8, 2))
    for k in range(8):
        qk = start.copy()
        qk.flat[k] += eps
        duv_dq[:, k, :] = (_map_unit(_homography(qk), pts) - uv) / eps
    q = start
    s = sample(uv)
    r, pc, sp = corr(s[:, 0])
    lam = 1e-3
    J = np.empty((n, 10))
    J[:, 9] = 1.0
    for _ in range(int(iterations)):
        a = float(pc @ o) / (sp * sp) if sp > 1e-9 else 0.0  # least-squares gain
        if not a > 0.0:
            break
        b = observed.mean() - a * s[:, 0].mean()
        J[:, :8] = a * (s[:, 1:2] * duv_dq[:, :, 0] + s[:, 2:3] * duv_dq[:, :, 1])
        J[:, 8] = s[:, 0]
        e = observed - (a * s[:, 0] + b)
        JtJ = J.T @ J
        step = np.linalg.solve(JtJ + lam * np.diag(np.diag(JtJ) + 1e-9), J.T @ e)
        trial = start + np.clip(q + step[:8].reshape(4, 2) - start, -max_move_px,
                                max_move_px)
        s_t = sample(_map_unit(_homography(trial), pts))
        r_t, pc_t, sp_t = corr(s_t[:, 0])
        if r_t > r:
            q, s, r, pc, sp = trial, s_t, r_t, pc_t, sp_t
            lam = max(lam * 0.3, 1e-6)
        else:
            lam *= 10.0
    return q, r


def _cyclic_next(points: np.ndarray) -> np.ndarray:
    return np.concatenate([points[1:], points[:1]])
