"""The printed marker as data and pictures: its spec, its image, its textured quad mesh.

A marker is either an ArUco/AprilTag code from an OpenCV dictionary or any square picture
(``template_image``, thesis fig. 5.2). The printed face is the black square (or picture) of
side ``size_m`` inside a white quiet zone of width ``quiet_zone_m``.

Marker frame ``M`` (see :mod:`follower.conventions`): origin at the centre of the black square,
+z out of the printed face (towards a viewer), +x to the image right, +y to the image top.

Pure module (numpy/OpenCV, no pydrake): the perception stage and the tests use it as it is;
:func:`follower.world.marker.add_marker_visual` registers the quad with a plant.
"""


from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

DEFAULT_MARKER_PIXELS = 480
"""Default side [px] of the black square in the texture (integer pixels per code cell)."""


@dataclass(kw_only=True)
class MarkerSpec:
    """What is printed on the target's back.

    Attributes:
        aruco_dictionary: OpenCV predefined dictionary name (``cv2.aruco.DICT_*`` without
            the module), e.g. ``"DICT_4X4_50"`` or ``"DICT_APRILTAG_36h11"``.
        aruco_id: marker id inside that dictionary.
        template_image: path to a square image file; if non-empty it replaces the ArUco
            marker (a picture or logo, detected by correlation).
        size_m: side of the black square of the code (or of the template picture) [m].
        quiet_zone_m: width of the white border printed around it [m].
    """

    aruco_dictionary: str = "DICT_4X4_50"
    aruco_id: int = 0
    template_image: str = ""
    size_m: float = 0.10
    quiet_zone_m: float = 0.02

    def validate(self) -> None:
        """Raises ValueError naming the field if a value is out of range."""
        if not (self.size_m > 0.0 and np.isfinite(self.size_m)):
            raise ValueError(f"MarkerSpec.size_m must be a positive number, got {self.size_m}")
        if not (self.quiet_zone_m >= 0.0 and np.isfinite(self.quiet_zone_m)):
            raise ValueError(
                f"MarkerSpec.quiet_zone_m must be >= 0, got {self.quiet_zone_m}"
            )
        if not self.template_image:
            dictionary = aruco_dictionary(self.aruco_dictionary)
            count = len(dictionary.bytesList)
            if not 0 <= int(self.aruco_id) < count:
                raise ValueError(
                    f"MarkerSpec.aruco_id {self.aruco_id} is out of range for "
                    f"{self.aruco_dictionary} (ids 0..{count - 1})"
                )


def aruco_dictionary(name: str):
    """The ``cv2.aruco.Dictionary`` called ``name`` (``"DICT_4X4_50"``, ``"DICT_APRILTAG_36h11"``).

    Raises:
        ValueError: naming ``aruco_dictionary`` and listing the known names.
    """
    key = str(name).strip()
    if key.startswith("cv2.aruco."):
        key = key[len("cv2.aruco.") :]
    known = sorted(n for n in dir(cv2.aruco) if n.startswith("DICT_"))
    if key not in known:
        # Accept the AprilTag names in either case (OpenCV has both spellings).
        matches = [n for n in known if n.lower() == key.lower()]
        if not matches:
            raise ValueError(
                f"aruco_dictionary: unknown dictionary {name!r}; known: {', '.join(known)}"
            )
        key = matches[0]
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, key))


def aruco_cells(name: str) -> int:
    """Cells across the black square of a dictionary's markers (code bits + 2 border)."""
    return int(aruco_dictionary(name).markerSize) + 2


def load_template(path: str | Path, *, field: str = "template_image") -> np.ndarray:
    """Reads a square template picture as uint8 (grey HxW or BGR HxWx3, OpenCV order).

    Raises:
        FileNotFoundError: the file does not exist (message names ``field`` and the path).
        ValueError: the file is not a readable image or is not square.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{field}: no such file: {path}")
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None or image.size == 0:
        raise ValueError(f"{field}: not a readable image: {path}")
    if image.dtype != np.uint8:
        image = cv2.normalize(image, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    if image.ndim == 3 and image.shape[2] == 4:
        # Composite transparent pixels onto white (the paper colour).
        alpha = image[:, :, 3:4].astype(np.float32) / 255.0
        rgb = image[:, :, :3].astype(np.float32)
        image = np.round(rgb * alpha + 255.0 * (1.0 - alpha)).astype(np.uint8)
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    height, width = image.shape[:2]
    if height != width:
        raise ValueError(f"{field}: template must be square, got {width}x{height} px: {path}")
    return np.ascontiguousarray(image)


def marker_core_image(spec: MarkerSpec, pixels: int = DEFAULT_MARKER_PIXELS) -> np.ndarray:
    """The black square alone (no quiet zone), about ``pixels`` wide.

    For an ArUco code the side is rounded to a whole number of pixels per cell, so the
    cells stay crisp under nearest-neighbour sampling. Grey (HxW) for codes; for a template,
    as loaded (grey or BGR), resized to ``pixels``.
    """
    spec.validate()
    pixels = int(pixels)
    if pixels < 4:
        raise ValueError(f"pixels must be >= 4, got {pixels}")
    if spec.template_image:
        template = load_template(spec.template_image)
        if template.shape[0] == pixels:
            return template
        interp = cv2.INTER_AREA if template.shape[0] > pixels else cv2.INTER_CUBIC
        return cv2.resize(template, (pixels, pixels), interpolation=interp)
    cells = aruco_cells(spec.aruco_dictionary)
    cell_px = max(1, int(round(pixels / cells)))
    dictionary = aruco_dictionary(spec.aruco_dictionary)
    return cv2.aruco.generateImageMarker(dictionary, int(spec.aruco_id), cells * cell_px, 1)


def quiet_zone_pixels(spec: MarkerSpec, core_pixels: int) -> int:
    """Width [px] of the white border for a black square ``core_pixels`` wide."""
    return int(round(spec.quiet_zone_m / spec.size_m * core_pixels))


def marker_image(spec: MarkerSpec, pixels: int = DEFAULT_MARKER_PIXELS) -> np.ndarray:
    """The printed face: the black square (about ``pixels`` wide) inside its white quiet zone.

    Returns uint8, grey (HxW) for an ArUco code, grey or BGR for a template picture. The
    black square occupies exactly ``size_m`` of the face when the face is printed at
    ``size_m / core_pixels`` metres per pixel (see :func:`printed_side_m`).

    Raises:
        ValueError: unknown dictionary, id out of range, bad size, unreadable or
            non-square template (the message names the field).
        FileNotFoundError: ``template_image`` does not exist.
    """
    core = marker_core_image(spec, pixels)
    border = quiet_zone_pixels(spec, core.shape[0])
    if border == 0:
        return core
    value = (255, 255, 255) if core.ndim == 3 else 255
    return cv2.copyMakeBorder(core, border, border, border, border, cv2.BORDER_CONSTANT,
                              value=value)


def printed_side_m(spec: MarkerSpec, pixels: int = DEFAULT_MARKER_PIXELS) -> float:
    """Side [m] of the printed quad so that its black square is exactly ``size_m``.

    Equals ``size_m + 2 * quiet_zone_m`` up to the rounding of the quiet zone to pixels.
    """
    core_px = marker_core_image(spec, pixels).shape[0]
    total_px = core_px + 2 * quiet_zone_pixels(spec, core_px)
    return spec.size_m * total_px / core_px


def write_marker_mesh(spec: MarkerSpec, directory: Path, name: str,
                      pixels: int = DEFAULT_MARKER_PIXELS) -> Path:
    """Writes ``name.obj``, ``name.mtl`` and ``name.png`` into ``directory``; returns the OBJ.

    The mesh is one quad (two triangles) of side :func:`printed_side_m` (= ``size_m +
    2 quiet_zone_m``) centred at the origin of M in its z = 0 plane: normal +z_M, image up
    +y_M, image right +x_M, triangles counter-clockwise as seen from +z (a viewer in
    front). The texture has a whole number of pixels per code cell so the bits stay crisp.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    image = marker_image(spec, pixels)
    half = 0.5 * printed_side_m(spec, pixels)
    png = directory / f"{name}.png"
    mtl = directory / f"{name}.mtl"
    obj = directory / f"{name}.obj"
    if not cv2.imwrite(str(png), image):
        raise OSError(f"could not write marker texture {png}")
    mtl.write_text(
        f"newmtl {name}\n"
        "Ka 1.0 1.0 1.0\n"
        "Kd 1.0 1.0 1.0\n"
        "Ks 0.0 0.0 0.0\n"
        "Ns 1.0\n"
        "d 1.0\n"
        "illum 1\n"
        f"map_Kd {png.name}\n"
    )
    # Vertices counter-clockwise seen from +z: bottom-left, bottom-right, top-right, top-left.
    # Texture v = 0 is the image bottom (OBJ convention), so image up is +y_M.
    obj.write_text(
        f"# marker quad {name}: side {2 * half:.6f} m, normal +z\n"
        f"mtllib {mtl.name}\n"
        f"o {name}\n"
        f"v {-half:.9f} {-half:.9f} 0\n"
        f"v {half:.9f} {-half:.9f} 0\n"
        f"v {half:.9f} {half:.9f} 0\n"
        f"v {-half:.9f} {half:.9f} 0\n"
        "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
        "vn 0 0 1\n"
        f"usemtl {name}\n"
        "f 1/1/1 2/2/1 3/3/1\n"
        "f 1/1/1 3/3/1 4/4/1\n"
    )
    return obj
