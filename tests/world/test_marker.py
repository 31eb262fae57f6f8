"""The marker's visual geometry in a plant (follower/world/marker.py)."""

from pathlib import Path

from follower.markers import MarkerSpec
from follower.world.marker import add_marker_visual


def test_add_marker_visual_registers_perception_geometry(tmp_path):
    from pydrake.geometry import Role, SceneGraph
    from pydrake.math import RigidTransform
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import SpatialInertia

    plant = MultibodyPlant(0.0)
    scene_graph = SceneGraph()
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    body = plant.AddRigidBody("b", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
    dut = add_marker_visual(plant, body, RigidTransform(), MarkerSpec(), Path(tmp_path), "mk")
    inspector = scene_graph.model_inspector()
    assert inspector.GetPerceptionProperties(dut) is not None
    assert inspector.GetIllustrationProperties(dut) is not None
    assert dut in inspector.GetGeometries(plant.GetBodyFrameIdOrThrow(body.index()),
                                          Role.kPerception)
