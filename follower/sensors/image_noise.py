"""Camera sensor noise: additive Gaussian noise on every frame, seeded per frame.

``noisy = clip(round(rgb + n), 0, 255)`` with ``n ~ N(0, sigma^2)`` drawn independently for
each pixel and colour channel (alpha untouched), from
``numpy.random.default_rng([seed, frame_key])``: the same seed and frame give the same
noise, whatever else the run does. :class:`ImageNoise` is the LeafSystem; the key is the
frame's time in microseconds.
"""

import numpy as np


def add_image_noise(rgba: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """A noisy copy of an (H, W, 4) uint8 RGBA image; ``sigma`` in grey levels of 0-255."""
    out = np.array(rgba, dtype=np.uint8, copy=True)
    if sigma <= 0.0:
        return out
    noise = rng.normal(0.0, sigma, size=out.shape[:2] + (3,))
    out[..., :3] = np.clip(np.rint(out[..., :3] + noise), 0, 255).astype(np.uint8)
    return out


def frame_rng(seed: int, time_s: float) -> np.random.Generator:
    """The generator of the frame taken at ``time_s``."""
    return np.random.default_rng([int(seed), int(round(time_s * 1e6))])
