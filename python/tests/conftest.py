"""Shared fixtures: the repository, the command-line binary built beside the package, a small
campaign."""

import os
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def binary() -> Path:
    """The `laservs` binary of the same tree (LASERVS_BIN, or the root's release build)."""
    given = os.environ.get("LASERVS_BIN")
    path = Path(given) if given else ROOT / "target" / "release" / "laservs"
    if not path.exists():
        found = shutil.which("laservs")
        if found is None:
            pytest.fail(f"no laservs binary at {path}: build it with `cargo build --release`")
        path = Path(found)
    return path


SMALL = """\
controllers = ["standard", "alternate", "epipolar", "trifocal"]

[campaign]
name = "small"
trials = 40
seed = 11
backend = "cpu"
record = 2


[surface]
kind = "sphere"
center = [0.0, 0.0, 45.0]
radius = 16.0

[[camera]]
center = [8.0, -5.0, 0.0]
look_at = [0.0, 0.0, 30.0]
f = 800.0
principal_point = [320.0, 240.0]
resolution = [640, 480]

[[camera]]
center = [-8.0, -5.0, 0.0]
look_at = [0.0, 0.0, 30.0]
f = 800.0
principal_point = [320.0, 240.0]
resolution = [640, 480]

[scenario]
start_cone_deg = 8
target_cone_deg = 8

[task]

[sensor]
pixel_noise_px = 0.5

[perturb]
camera_rotation_deg = { uniform = [0.0, 3.0] }
focal_scale = { uniform = [-0.05, 0.05] }
"""


@pytest.fixture()
def small(tmp_path: Path) -> Path:
    """A small two-camera campaign as a file."""
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    return path
