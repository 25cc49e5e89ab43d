"""ROS 2 test fixtures: a private DDS domain per test run and a fresh context per test.

Each test run takes a ROS domain id no other run on this machine holds (a lock
file per id in the temp folder) and keeps discovery on this host, so parallel
runs do not hear each other.
"""

from __future__ import annotations

import fcntl
import os
import random
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest
from ros_helpers import DOMAIN_IDS, Ros

from mrta.plan import Plan
from mrta.problem import Problem


@pytest.fixture(scope="session")
def ros_domain() -> Iterator[int]:
    """A ROS domain id held by this test run alone; set in the environment for children too."""
    lock_dir = Path(tempfile.gettempdir())
    ids = list(DOMAIN_IDS)
    random.Random().shuffle(ids)  # unseeded on purpose: spread parallel runs over the range
    for domain in ids:
        handle = (lock_dir / f"mrta-ros-domain-{domain}.lock").open("w")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        saved = {k: os.environ.get(k) for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
        os.environ["ROS_DOMAIN_ID"] = str(domain)
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        try:
            yield domain
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
            fcntl.flock(handle, fcntl.LOCK_UN)
            handle.close()
        return
    pytest.skip("every ROS domain id 1..101 is held by another test run")


@pytest.fixture
def ros(ros_domain: int) -> Iterator[Ros]:
    """A fresh context on this run's domain, closed after the test."""
    r = Ros(ros_domain)
    try:
        yield r
    finally:
        r.close()


@pytest.fixture(scope="module")
def planned() -> tuple[Problem, Plan]:
    """Paper scenario, 6 tasks, seed 3, planned by the paper's ACO (for the export tests)."""
    from mrta.generate import paper_scenario
    from mrta.result import solve

    problem = paper_scenario(6, seed=3)
    return problem, solve(problem, "aco-paper", seed=3, params={"iterations": 10}).plan
