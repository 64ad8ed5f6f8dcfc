"""Test setup: offline machines get the Cassie model from ../shared/menagerie."""

import os
import pathlib

import numpy as np
import pytest

_SHARED = pathlib.Path(__file__).resolve().parents[2] / "shared" / "menagerie"
if "MENAGERIE_ROOT" not in os.environ and _SHARED.is_dir():
    os.environ["MENAGERIE_ROOT"] = str(_SHARED)


@pytest.fixture(scope="session")
def robot():
    from tsloco.robot.model import robot_model

    return robot_model()


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
