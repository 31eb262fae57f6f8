"""The marker's visual geometry in a Drake plant (the pure parts are :mod:`follower.markers`).

Only :func:`add_marker_visual` needs pydrake (imported inside it).
"""

from pathlib import Path

from follower.markers import MarkerSpec, write_marker_mesh


def add_marker_visual(plant, body, X_BM, spec: MarkerSpec, directory: Path, name: str):
    """Registers the marker quad as visual geometry on ``body`` at pose ``X_BM``.

    Writes the mesh files into ``directory`` (:func:`write_marker_mesh`) and registers a
    ``Mesh`` with illustration (Meshcat) and perception (camera) roles; the diffuse texture
    comes from the MTL's ``map_Kd``. Returns the GeometryId. Must be called before
    ``plant.Finalize()``.
    """
    from pydrake.geometry import (
        GeometryInstance,
        IllustrationProperties,
        Mesh,
        PerceptionProperties,
    )

    obj = write_marker_mesh(spec, directory, name)
    instance = GeometryInstance(X_BM, Mesh(str(obj.resolve()), 1.0), name)
    instance.set_illustration_properties(IllustrationProperties())
    instance.set_perception_properties(PerceptionProperties())
    return plant.RegisterVisualGeometry(body, instance)
