"""The layers point one way (DESIGN.md): a lower layer never imports a higher one.

* ``follower/perception``, ``estimation``, ``planning``, ``control``, ``sensors`` (the
  stages) import neither ``follower.world``, ``follower.scene`` / ``follower.scene_spec``,
  ``follower.runner`` nor ``diagrams``;
* nothing in ``follower/`` imports ``diagrams``, not even by a module-name string;
* the pure modules of the stages import no pydrake (the LeafSystems, ``*_system.py``, do);
* the scene schema imports no LeafSystem module.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
LIBRARY = ROOT / "follower"
STAGES = ("perception", "estimation", "planning", "control", "sensors")
STAGE_FORBIDDEN = ("follower.world", "follower.scene", "follower.scene_spec", "follower.runner",
                   "follower.run_output", "diagrams")
# Pure modules of a stage that wrap Drake by design (RgbdSensor set-up, plotting helpers).
DRAKE_ALLOWED = {"follower/sensors/camera.py"}


def imports_of(path: Path) -> list[str]:
    """Every module an ``import`` / ``from ... import`` in ``path`` names (relative ones
    resolved), at any depth (imports inside functions count)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = ".".join(path.relative_to(ROOT).with_suffix("").parts[:-1])
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                names.append(".".join(base + ([node.module] if node.module else [])))
            else:
                names.append(node.module)
    return names


def names(module: str, prefixes) -> bool:
    return any(module == p or module.startswith(p + ".") for p in prefixes)


def modules(folder: Path):
    return sorted(p for p in folder.rglob("*.py") if "__pycache__" not in p.parts)


@pytest.mark.parametrize("stage", STAGES)
def test_a_stage_imports_no_higher_layer(stage):
    bad = [(p.relative_to(ROOT).as_posix(), m) for p in modules(LIBRARY / stage)
           for m in imports_of(p) if names(m, STAGE_FORBIDDEN)]
    assert not bad, f"lower layer imports a higher one: {bad}"


def test_the_library_never_reaches_up_into_diagrams():
    bad = []
    for path in modules(LIBRARY):
        text = path.read_text()
        bad += [(path.relative_to(ROOT).as_posix(), m) for m in imports_of(path)
                if names(m, ("diagrams",))]
        if '"diagrams.' in text or "'diagrams." in text:  # importlib by string
            bad.append((path.relative_to(ROOT).as_posix(), "a 'diagrams.' module string"))
    assert not bad, bad


@pytest.mark.parametrize("stage", STAGES)
def test_pure_stage_modules_import_no_pydrake(stage):
    bad = [(p.relative_to(ROOT).as_posix(), m) for p in modules(LIBRARY / stage)
           if not p.stem.endswith("_system") and p.name != "__init__.py"
           and p.relative_to(ROOT).as_posix() not in DRAKE_ALLOWED
           for m in imports_of(p) if names(m, ("pydrake",))]
    assert not bad, f"pure modules import pydrake: {bad}"


def test_the_scene_schema_imports_no_leaf_system():
    bad = [m for m in imports_of(LIBRARY / "scene_spec.py")
           if m.endswith("_system") or names(m, ("pydrake", "follower.world", "diagrams"))]
    assert not bad, bad


def test_the_checker_sees_a_violation(tmp_path):
    """The check itself can fail: a module importing diagrams is caught."""
    fake = ROOT / "follower" / "perception" / "_layer_probe.py"
    fake.write_text("def f():\n    from diagrams.follow import build\n    return build\n")
    try:
        assert names(imports_of(fake)[0], STAGE_FORBIDDEN)
        with pytest.raises(AssertionError):
            test_a_stage_imports_no_higher_layer("perception")
    finally:
        fake.unlink()
