"""Shared fixtures: the repository's files, the rayonet tool and one Reconstructor of the
bundled model for the whole session (loading it and compiling kernels is the slow part)."""
import os
import shutil
from pathlib import Path

import pytest

import rayonet

REPO = Path(__file__).resolve().parents[2]
CHAIR = REPO / "examples" / "images" / "chair.png"


@pytest.fixture(scope="session")
def reconstructor() -> rayonet.Reconstructor:
    return rayonet.Reconstructor()


@pytest.fixture(scope="session")
def rayonet_tool() -> str:
    """The command line tool, for making datasets: $RAYONET_TOOL, else rayonet on PATH, else
    the build tree's."""
    if "RAYONET_TOOL" in os.environ:
        tool = os.environ["RAYONET_TOOL"]
        assert os.access(tool, os.X_OK), f"RAYONET_TOOL={tool} is not an executable"
        return tool
    tool = shutil.which("rayonet") or str(REPO / "build" / "bin" / "rayonet")
    if not os.access(tool, os.X_OK):
        pytest.skip("no rayonet tool (set RAYONET_TOOL) to make a dataset with")
    return tool
