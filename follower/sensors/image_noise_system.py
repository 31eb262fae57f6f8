"""``ImageNoise``: the LeafSystem around :mod:`follower.sensors.image_noise`."""

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from follower.sensors.image_noise import add_image_noise, frame_rng


class ImageNoise(LeafSystem):
    """Adds seeded Gaussian noise to a camera's colour image.

    .. pydrake_system::

        name: ImageNoise
        input_ports:
        - color_image
        output_ports:
        - color_image

    Ports:

    * ``color_image`` (input): ``ImageRgba8U``, e.g. an ``RgbdSensor``'s.
    * ``color_image`` (output): the same size, RGB plus ``N(0, sigma^2)`` grey levels per
      pixel and channel, rounded and clipped to 0-255; alpha unchanged. Direct feedthrough
      (computed when evaluated: the camera renders only then).

    Args:
        width_px, height_px: the image size.
        sigma: noise standard deviation in grey levels (> 0).
        seed: the run's seed; the noise of a frame depends on it and the frame's time only.
    """

    def __init__(self, *, width_px: int, height_px: int, sigma: float, seed: int):
        super().__init__()
        if not sigma > 0.0:
            raise ValueError(f"ImageNoise: sigma must be > 0, got {sigma}")
        self._sigma, self._seed = float(sigma), int(seed)
        model = AbstractValue.Make(ImageRgba8U(width_px, height_px))
        self._color_image_input = self.DeclareAbstractInputPort("color_image", model)
        self._color_image_output = self.DeclareAbstractOutputPort(
            "color_image", lambda: AbstractValue.Make(ImageRgba8U(width_px, height_px)),
            self._calc)

    def _calc(self, context, output) -> None:
        image = self._color_image_input.Eval(context)
        noisy = add_image_noise(image.data, self._sigma,
                                frame_rng(self._seed, context.get_time()))
        out = output.get_mutable_value()
        out.mutable_data[:] = noisy
