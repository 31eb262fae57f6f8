"""The architecture refactor changes no behaviour: same seed, same recording, bit for bit.

The saved recordings were made with ``follower run SCENE --duration 6`` before the refactor.
"""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
BASELINE = ROOT / "tests" / "data" / "baseline"


@pytest.mark.slow
@pytest.mark.parametrize("scene", ["thesis_park", "leader_robot", "odometry_square"])
def test_recording_matches_the_one_saved_before_the_refactor(scene, tmp_path):
    exe = Path(sys.executable).with_name("follower")
    subprocess.run([str(exe), "run", str(ROOT / "scenes" / f"{scene}.yaml"), "--duration", "6",
                    "--record", str(tmp_path / "run"), "--quiet"], check=True,
                   env={**os.environ}, capture_output=True)
    with np.load(BASELINE / f"{scene}.npz", allow_pickle=False) as old, \
            np.load(tmp_path / "run" / "recording.npz", allow_pickle=False) as new:
        assert sorted(old.keys()) == sorted(new.keys())
        for key in old.keys():
            np.testing.assert_array_equal(new[key], old[key], err_msg=key)
