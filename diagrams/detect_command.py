"""``follower detect IMAGE... (--aruco DICT [--id N] | --template FILE) [--annotate DIR]``.

Runs a detector on image files and prints JSON: one entry per detection with the file,
id (ArUco) or score (template), and the corners ``[[x, y]] x 4`` in the documented order
(top-left, top-right, bottom-right, bottom-left of the printed marker).

The template (correlation) detector works at a bounded resolution: a photo whose longer
side exceeds ``--max-side`` (default 1600 px) is reduced to it first and the corners mapped
back, so a 6000 x 4000 photo costs what a 1600 x 1067 one does (it took minutes at full
size). ``--id`` must be an id of the dictionary.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from follower.errors import UserError
from follower.perception.correlation import CorrelationDetector, CorrelationParams


def add_arguments(parser) -> None:
    parser.add_argument("images", nargs="+", help="image files (PNG, JPEG, ...)")
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--aruco", metavar="DICT", help="ArUco/AprilTag dictionary, "
                       "e.g. DICT_4X4_50 or DICT_APRILTAG_36h11")
    group.add_argument("--template", metavar="FILE", help="square template picture")
    parser.add_argument("--id", type=int, default=None,
                        help="only this ArUco id (0 to the dictionary's size - 1)")
    parser.add_argument("--threshold", type=float, default=None,
                        help="correlation threshold (template only)")
    default_side = CorrelationParams().max_image_side_px
    parser.add_argument("--max-side", type=int, default=None, metavar="PX",
                        help="template only: the working resolution; larger images are "
                        f"reduced so that their longer side is PX (default {default_side}, "
                        "which bounds the time per image; 0 = full size, slow on large "
                        "photos); a marker should be >= 20 px wide after the reduction")
    parser.add_argument("--annotate", metavar="DIR", default=None,
                        help="write each image with the detections drawn into DIR, as "
                        "NNN_<name>_detections.png (NNN = the image's position in the "
                        "arguments, so same-named images of different folders never "
                        "overwrite each other)")


def _detector(args):
    from follower.markers import aruco_dictionary, load_template
    from follower.perception.aruco import ArucoMarkerDetector, ArucoParams

    if args.aruco:
        for option, value in (("--threshold", args.threshold), ("--max-side", args.max_side)):
            if value is not None:
                raise UserError(f"{option}: only valid with --template (the ArUco detector "
                                "reads ids at full resolution)")
        try:
            size = len(aruco_dictionary(args.aruco).bytesList)
        except ValueError as error:
            raise UserError(f"--aruco: {error}") from None
        if args.id is not None and not 0 <= args.id < size:
            raise UserError(f"--id: {args.id} is not an id of {args.aruco} (ids 0 to "
                            f"{size - 1})")
        try:
            params = ArucoParams(dictionary=args.aruco,
                                 target_ids=[] if args.id is None else [args.id])
            return ArucoMarkerDetector(params)
        except ValueError as error:
            raise UserError(f"--aruco: {error}") from None
    if args.id is not None:
        raise UserError("--id: only valid with --aruco")
    try:
        template = load_template(args.template, field="--template")
    except (FileNotFoundError, ValueError) as error:
        raise UserError(str(error)) from None
    params = CorrelationParams()
    if args.threshold is not None:
        params.threshold = float(args.threshold)
    if args.max_side is not None:
        params.max_image_side_px = int(args.max_side)
    try:
        params.validate()
    except ValueError as error:
        option = "--max-side" if "max_image_side_px" in str(error) else "--threshold"
        raise UserError(f"{option}: {error}") from None
    try:
        return CorrelationDetector(template, params)
    except ValueError as error:
        raise UserError(f"--template: {args.template}: {error}") from None


def annotate(image: np.ndarray, detections) -> np.ndarray:
    """A copy of ``image`` (BGR) with each detection's outline, corner 0 and label drawn."""
    out = image.copy() if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    for d in detections:
        pts = np.round(d.corners).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(out, [pts], True, (0, 255, 0), 2)
        cv2.circle(out, tuple(int(v) for v in pts[0, 0]), 4, (0, 0, 255), -1)
        label = f"id {d.marker_id}" if d.marker_id >= 0 else f"r {d.score:.2f}"
        cv2.putText(out, label, tuple(int(v) for v in pts[0, 0] + [0, -6]),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 0, 0), 1)
    return out


def annotated_name(index: int, path: Path) -> str:
    """File name of the annotated copy of the ``index``-th input image (unique per run)."""
    return f"{index:03d}_{path.stem}_detections.png"


def run(args) -> int:
    detector = _detector(args)
    images = []
    for name in args.images:
        path = Path(name)
        if not path.exists():
            raise UserError(f"{name}: no such file")
        if not path.is_file():
            raise UserError(f"{name}: not a file")
        image = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if image is None:
            raise UserError(f"{name}: not a readable image")
        images.append((path, image))
    annotate_dir = Path(args.annotate) if args.annotate else None
    if annotate_dir is not None:
        try:
            annotate_dir.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise UserError(f"--annotate: {annotate_dir}: {error.strerror}") from None
    entries = []
    for index, (path, image) in enumerate(images):
        result = detector.detect(image)
        detections = result.detections
        if args.aruco and args.id is not None:
            detections = [d for d in detections if d.marker_id == args.id]
        for d in detections:
            entry = {"file": str(path)}
            if args.aruco:
                entry["id"] = int(d.marker_id)
            else:
                entry["score"] = round(float(d.score), 6)
            entry["corners"] = [[round(float(x), 3), round(float(y), 3)] for x, y in d.corners]
            entries.append(entry)
        if annotate_dir is not None:
            target = annotate_dir / annotated_name(index, path)
            if not cv2.imwrite(str(target), annotate(image, detections)):
                raise UserError(f"--annotate: {target}: could not write")
    print(json.dumps(entries, indent=1))
    return 0
