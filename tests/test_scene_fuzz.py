"""Property-based fuzzing of the scene loader and of ``follower run`` (issue 9), with Hypothesis.

Valid scenes (the shipped ones and one that sets every block) are mutated by class: wrong
types, NaN / infinities, huge and negative numbers, YAML number spellings, missing and
unknown keys, plausible values, aliases and merge keys (bombs too), deep nesting, and raw
bytes (binary, Latin-1, UTF-16, truncation). For every example:

* the loader: a :class:`~follower.scene.Scene` or one :class:`UserError` line naming the
  file, nothing else, in under 2 s; an accepted scene's resolved copy loads again;
* ``follower run`` (a long-lived worker process, ``tests/scene_fuzz_worker.py``): exit code 0
  or 2, never a traceback, an abort (the worker dying) or a hang; at most one line on
  stderr; under 2 s to the verdict (the scene loaded and checked); nothing written on exit
  2, the run folder on exit 0; no temporary folder left.

Times are the process's CPU time (the test machines are shared; the wall time is logged).
Example counts: profile ``ci`` (default) runs 60 loader examples and 15 runs;
``HYPOTHESIS_PROFILE=long`` runs ``FOLLOWER_FUZZ_EXAMPLES`` (default 3000) and a tenth of
that as runs. ``FOLLOWER_FUZZ_LOG=FILE`` appends one JSON line per example (class, verdict)
for the table of a closing note.
"""

import copy
import gc
import json
import math
import os
import select
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from follower.errors import UserError
from follower.scene import Scene, load_scene, load_scene_text, scene_to_yaml

ROOT = Path(__file__).resolve().parents[1]
_LONG = int(os.environ.get("FOLLOWER_FUZZ_EXAMPLES", "3000"))
# No Hypothesis deadline (wall time, on a shared machine): each test bounds the CPU time.
# CI draws the same examples every run (derandomized: a submission's CI cannot fail on luck);
# the long profile explores (HYPOTHESIS_PROFILE=long, FOLLOWER_FUZZ_EXAMPLES).
settings.register_profile("ci", max_examples=60, deadline=None, derandomize=True,
                          database=None,
                          suppress_health_check=[HealthCheck.too_slow,
                                                 HealthCheck.data_too_large])
settings.register_profile("long", max_examples=_LONG, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow,
                                                 HealthCheck.data_too_large])
PROFILE = settings.get_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci")
                               if os.environ.get("HYPOTHESIS_PROFILE") in ("ci", "long")
                               else "ci")
RUN_EXAMPLES = 15 if PROFILE.max_examples <= 60 else max(15, PROFILE.max_examples // 10)

FULL = """\
name: full
seed: 3
duration_s: 5.0
robot: {start_xy_m: [0.0, 0.0], start_yaw_deg: 10.0, max_speed_mps: 2.0}
target:
  name: alice
  path: {waypoints_m: [[1.5, 0.0], [4.0, 1.0]], speed_mps: 0.9, start_time_s: 0.5}
  marker: {marker: {aruco_dictionary: DICT_4X4_50, aruco_id: 0, size_m: 0.1},
           height_m: 1.05, yaw_deg: 5.0}
passers_by:
  - name: bob
    path: {samples_txy: [[0.0, 3.0, 2.0], [2.0, 3.0, 0.5], [4.0, 3.0, -1.0]]}
    marker: {marker: {aruco_id: 7}, placement: chest}
obstacles:
  - {name: box1, shape: box, size_m: [0.5, 0.5, 0.8], xy_m: [2.5, -1.5], yaw_deg: 30}
  - {name: bush, shape: sphere, size_m: [0.4], xy_m: [3.0, 2.5], solid: false}
  - {name: post, shape: cylinder, size_m: [0.1, 1.5], xy_m: [5.0, 0.0]}
follow:
  camera: {width_px: 256, height_px: 256, horizontal_fov_deg: 60.0}
  detector: {rate_hz: 10.0, max_range_m: 15.0}
  tracker: {acceleration_sigma_mps2: 0.7}
  lidar: {num_beams: 180, max_range_m: 8.0}
  vfh: {sector_deg: 15.0}
  controller: {distance_pid: {kp: 1.0}, bearing_pid: {kp: 2.0}}
  odometry: {integration: arc}
  drive: {wheel_radius_scale: 1.0}
variation: null
faults:
  camera_blackouts_s: [[1.0, 1.5]]
  frame_drop_probability: 0.1
  lidar_beam_dropout_probability: 0.1
  lidar_extra_noise_sigma_m: 0.01
  encoder_noise_rad: 0.001
  wheel_slip_fraction: 0.02
"""

BASES = {p.stem: p.read_text() for p in sorted((ROOT / "scenes").glob("*.yaml"))}
BASES["full"] = FULL
BASE_DATA = {name: yaml.safe_load(text) for name, text in BASES.items()}
PLACEHOLDER = "__FUZZ__"


def _paths(node, prefix=()):
    """Every (path, value) in the data, containers included."""
    yield prefix, node
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _paths(value, prefix + (key,))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _paths(value, prefix + (i,))


def _set(data, path, value):
    if not path:
        return value
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return data


def _dump(data) -> str:
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, allow_unicode=True,
                          width=100)


SCALARS = st.one_of(st.text(max_size=12), st.integers(-10**6, 10**6), st.booleans(),
                    st.none(), st.floats(allow_nan=True, allow_infinity=True))
ANY_VALUE = st.recursive(SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=3)),
    max_leaves=8)
YAML_NUMBERS = ["1e-2", "2.0e1", "1.0e6", ".5", "+1", "-0", "0x1A", "0o17", "017", "1_000",
                "1:30", "inf", "-inf", "nan", ".Inf", "-.INF", ".NaN", "1e400", "-1e400",
                "0b101", "1,5", "1.5.2", "'3.0'", '"1e3"', "0.1e-3", "1E+2", "٣", "1e", "e3",
                "0.", "00", "'.inf'", "'nan'", "~", "null", "yes", "off", "2001-12-14"]


def _numeric_paths(data):
    return [p for p, v in _paths(data) if p and isinstance(v, int | float)
            and not isinstance(v, bool)]


@st.composite
def mutated_scene(draw) -> tuple[str, bytes]:
    """(class, file bytes) of a mutated valid scene."""
    name = draw(st.sampled_from(sorted(BASES)))
    data = copy.deepcopy(BASE_DATA[name])
    kind = draw(st.sampled_from(CLASSES))
    paths = [p for p, _ in _paths(data) if p]
    numeric = _numeric_paths(data) or paths
    mappings = [p for p, v in _paths(data) if isinstance(v, dict)]
    if kind == "wrong_type":
        path = draw(st.sampled_from(paths))
        return kind, _dump(_set(data, path, draw(ANY_VALUE))).encode()
    if kind == "non_finite":
        path = draw(st.sampled_from(numeric))
        value = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
        return kind, _dump(_set(data, path, value)).encode()
    if kind == "huge":
        path = draw(st.sampled_from(numeric))
        value = draw(st.sampled_from([1e300, -1e300, 1e12, -1e12, 10**20, -10**20, 1.7e308,
                                      5e-324, 2**63, 10**400]))
        return kind, _dump(_set(data, path, value)).encode()
    if kind == "negative":
        path = draw(st.sampled_from(numeric))
        value = draw(st.sampled_from([-1, 0, -1e-9, -0.5]))
        return kind, _dump(_set(data, path, value)).encode()
    if kind == "plausible":
        for _ in range(draw(st.integers(1, 3))):
            path = draw(st.sampled_from(numeric))
            old = _get(data, path)
            value = draw(st.one_of(st.floats(-20, 20, allow_nan=False),
                                   st.floats(0.2, 5.0).map(lambda f, o=old: o * f),
                                   st.integers(-5, 500)))
            data = _set(data, path, value)
        return kind, _dump(data).encode()
    if kind == "yaml_number":
        path = draw(st.sampled_from(numeric))
        text = _dump(_set(data, path, PLACEHOLDER))
        return kind, text.replace(PLACEHOLDER, draw(st.sampled_from(YAML_NUMBERS)), 1).encode()
    if kind == "missing_key":
        path = draw(st.sampled_from([p for p in paths if isinstance(p[-1], str)] or paths))
        parent = _get(data, path[:-1])
        del parent[path[-1]]
        return kind, _dump(data).encode()
    if kind == "unknown_key":
        path = draw(st.sampled_from(mappings))
        key = draw(st.text(alphabet="abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=12))
        _get(data, path)[key] = draw(ANY_VALUE)
        return kind, _dump(data).encode()
    if kind == "alias":
        return kind, _alias_text(draw, data).encode()
    if kind == "deep_nesting":
        path = draw(st.sampled_from(paths))
        depth = draw(st.one_of(st.integers(1, 40), st.integers(40, 5000)))
        opener = draw(st.sampled_from(["[", "{a: "]))
        closer = "]" if opener == "[" else "}"
        text = _dump(_set(data, path, PLACEHOLDER))
        return kind, text.replace(PLACEHOLDER, opener * depth + "1" + closer * depth, 1).encode()
    assert kind == "bytes"
    return kind, _byte_mutation(draw, BASES[name])


CLASSES = ["wrong_type", "non_finite", "huge", "negative", "plausible", "yaml_number",
           "missing_key", "unknown_key", "alias", "deep_nesting", "bytes"]


def _get(data, path):
    node = data
    for key in path:
        node = node[key]
    return node


def _alias_text(draw, data) -> str:
    """Anchors and aliases: a shared subtree, a merge-key chain, or an alias bomb."""
    how = draw(st.sampled_from(["shared", "merge_chain", "bomb"]))
    if how == "shared":  # PyYAML writes a repeated object as &id001 ... *id001
        paths = [p for p, v in _paths(data) if p and isinstance(v, dict | list)]
        if paths:
            source, target = draw(st.sampled_from(paths)), draw(st.sampled_from(paths))
            if target[:len(source)] != source:
                data = _set(data, target, _get(data, source))
        return _dump(data)
    data.pop("passers_by", None)
    depth, fan = draw(st.integers(1, 9)), draw(st.integers(1, 10))
    if how == "merge_chain":
        lines = ["passers_by:", "  - &m0 {name: a, path: {waypoints_m: [[0, 5], [1, 5]]}}"]
        for d in range(1, depth + 1):
            refs = ", ".join([f"*m{d - 1}"] * fan)
            lines.append(f"  - &m{d} {{<<: [{refs}], name: b{d}}}")
        return _dump(data) + "\n".join(lines) + "\n"
    where = draw(st.sampled_from(["robot: {start_xy_m: *b%d}", "x_unknown: *b%d",
                                  "passers_by: *b%d"]))
    lines = ["x_bombs:", "  - &b0 [1.0, 2.0]"]
    for d in range(1, depth + 1):
        lines.append(f"  - &b{d} [{', '.join([f'*b{d - 1}'] * fan)}]")
    data.pop("robot", None)
    return _dump(data) + "\n".join(lines) + "\n" + where % depth + "\n"


def _byte_mutation(draw, text: str) -> bytes:
    how = draw(st.sampled_from(["flip", "insert", "truncate", "latin1", "utf16", "binary"]))
    data = bytearray(text.encode())
    if how == "flip":
        for _ in range(draw(st.integers(1, 8))):
            i = draw(st.integers(0, len(data) - 1))
            data[i] = draw(st.integers(0, 255))
    elif how == "insert":
        i = draw(st.integers(0, len(data)))
        data[i:i] = draw(st.binary(min_size=1, max_size=16))
    elif how == "truncate":
        data = data[:draw(st.integers(0, len(data)))]
    elif how == "latin1":
        return (text.replace("name: ", "name: caf\xe9", 1)).encode("latin-1", "replace")
    elif how == "utf16":
        return text.encode(draw(st.sampled_from(["utf-16", "utf-16-le", "utf-32"])))
    else:
        return draw(st.binary(min_size=0, max_size=512))
    return bytes(data)


def _log(kind: str, verdict: str, **extra) -> None:
    target = os.environ.get("FOLLOWER_FUZZ_LOG")
    if target:
        with open(target, "a") as f:
            f.write(json.dumps({"class": kind, "verdict": verdict, **extra}) + "\n")


_SCRATCH = Path(tempfile.mkdtemp(prefix="follower-fuzz-"))
_WARM = []


def _warm_up() -> None:
    """The first load imports pydrake and measures the robot model (seconds, once per
    process); the 2 s bound is on the loader's own work."""
    if not _WARM:
        load_scene_text(FULL, filename="full.yaml")
        _WARM.append(True)


@given(mutated_scene())
@settings(PROFILE)
def test_the_loader_gives_a_scene_or_one_located_line(example):
    kind, data = example
    _warm_up()
    path = _SCRATCH / "scene.yaml"
    path.write_bytes(data)

    def verdict():
        start, cpu = time.perf_counter(), time.process_time()
        try:
            scene = load_scene(path)
        except UserError as error:
            scene, message = None, str(error)
            assert "\n" not in message and message.startswith(str(path)), message
        return scene, time.perf_counter() - start, time.process_time() - cpu

    scene, elapsed, cpu = verdict()
    # The CPU time: the machine may be shared (wall time is logged too). A slow input is
    # slow every time; a one-off pause (the collector, the machine) is measured again.
    if cpu >= 2.0:
        gc.collect()
        scene, elapsed, cpu = verdict()
    assert cpu < 2.0, (kind, cpu, elapsed)
    if scene is not None:
        assert isinstance(scene, Scene)
        again = load_scene_text(scene_to_yaml(scene), filename="resolved.yaml")
        assert scene_to_yaml(again) == scene_to_yaml(scene)
    _log(kind, "exit 2" if scene is None else "exit 0", layer="loader",
         seconds=round(elapsed, 4), cpu_s=round(cpu, 4))


class _Worker:
    """The ``follower run`` worker process (restarted when it dies)."""

    def __init__(self, tmp: Path):
        self.tmp = tmp
        self.proc = None

    def start(self):
        env = {**os.environ, "TMPDIR": str(self.tmp), "PYTHONPATH": str(ROOT)}
        self.proc = subprocess.Popen(
            [sys.executable, str(ROOT / "tests" / "scene_fuzz_worker.py")],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env, text=True, cwd=str(ROOT))

    def ask(self, request: dict, timeout_s: float) -> dict | str:
        """The reply, or "abort" (the worker died) or "hang" (no reply in time)."""
        if self.proc is None or self.proc.poll() is not None:
            self.start()
        self.proc.stdin.write(json.dumps(request) + "\n")
        self.proc.stdin.flush()
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout_s)
        if not ready:
            self.proc.kill()
            self.proc.wait()
            self.proc = None
            return "hang"
        line = self.proc.stdout.readline()
        if not line:
            self.proc.wait()
            self.proc = None
            return "abort"
        return json.loads(line)

    def close(self):
        if self.proc is not None and self.proc.poll() is None:
            self.proc.stdin.close()
            self.proc.wait(timeout=30)


@pytest.fixture(scope="module")
def worker(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("worker_tmp")
    w = _Worker(tmp)
    yield w
    w.close()


@pytest.mark.slow
def test_follower_run_exits_0_or_2_and_never_crashes(worker, tmp_path_factory):
    scratch = tmp_path_factory.mktemp("runs")
    counter = iter(range(10**9))

    @given(mutated_scene())
    @settings(PROFILE, max_examples=RUN_EXAMPLES, deadline=None)
    def check(example):
        kind, data = example
        folder = scratch / f"{next(counter)}"
        folder.mkdir()
        scene = folder / "scene.yaml"
        scene.write_bytes(data)
        record, stderr = folder / "rec", folder / "stderr.txt"
        reply = worker.ask({"scene": str(scene), "record": str(record), "stderr": str(stderr),
                            "duration": 0.1}, timeout_s=300.0)
        err = stderr.read_text(errors="replace") if stderr.exists() else ""
        if isinstance(reply, str):
            _log(kind, reply, layer="run")
            pytest.fail(f"{reply} on a {kind} scene:\n{data[:2000]!r}\n{err[-2000:]}")
        lines = err.strip().splitlines()
        verdict = ("traceback" if reply["traceback"] else f"exit {reply['code']}")
        _log(kind, verdict, layer="run", verdict_s=reply["verdict_s"],
             verdict_cpu_s=reply["verdict_cpu_s"], total_s=round(reply["total_s"], 3))
        assert not reply["traceback"] and reply["code"] in (0, 2), (kind, reply, err[-3000:])
        assert len(lines) <= 1, (kind, err[-3000:])
        assert reply["verdict_cpu_s"] is not None and reply["verdict_cpu_s"] < 2.0, (kind, reply)
        if reply["code"] == 2:
            assert len(lines) == 1 and not record.exists()
        else:
            assert {p.name for p in record.iterdir()} == {"recording.npz", "metrics.json",
                                                         "meta.json", "scene.yaml"}
        assert list(worker.tmp.iterdir()) == [], list(worker.tmp.iterdir())

    check()
