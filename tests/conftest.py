"""Shared fixtures, and the order the tests run in. `make test` runs them on every core
(pytest-xdist, `--dist loadgroup`): tests that share a costly module fixture carry one
`xdist_group`, so that one worker builds it once."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeVar

import numpy as np
import pytest

from core_controller.dynamics import BipedModel
from core_controller.robot import ACTUATED_JOINTS, BipedDescription
from experiments.sweeps.search import Search
from experiments.validation import random_configuration

S = TypeVar("S", bound=Search)


@pytest.fixture(scope="session")
def robot() -> BipedDescription:
    return BipedDescription()


@pytest.fixture(scope="session")
def model(robot: BipedDescription) -> BipedModel:
    return BipedModel(robot)


def random_state(robot: BipedDescription, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random state in backend conventions (joints in ACTUATED_JOINTS order), joints inside their limits."""
    return random_configuration(robot, rng), rng.normal(size=6 + len(ACTUATED_JOINTS))


@pytest.hookimpl(trylast=True)
def searches_of(kind: type[S], searches: Sequence[Search]) -> list[S]:
    """A plan's searches, each checked to be of the class that sweep kind makes."""
    assert all(isinstance(s, kind) for s in searches), [type(s).__name__ for s in searches]
    return [s for s in searches if isinstance(s, kind)]


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The slow tests first (in their order), so that on several workers the quick ones fill in
    around them and no slow one is left running alone at the end."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
