"""Tests of the PyVRP and OR-Tools adapters for Li & Lim instances."""

from __future__ import annotations

from pathlib import Path

import pytest

from mrta.bench.peers_pdptw import PEERS, vehicle_cost
from mrta.lilim import check_solution, read_lilim_data

SMALL = Path(__file__).parent.parent / "data" / "lilim" / "lr101_5.txt"


@pytest.mark.slow
@pytest.mark.parametrize("peer", sorted(PEERS))
def test_peer_finds_the_optimum_of_a_small_instance(peer: str) -> None:
    """Both peers find a feasible plan with 5 vehicles (milp's optimum, 345.20) in 1 s."""
    data = read_lilim_data(SMALL)
    check = check_solution(data, PEERS[peer](data, 1.0, 0))
    assert check.is_feasible, check.errors
    assert check.num_vehicles == 5
    assert check.distance == pytest.approx(345.2013, abs=1e-3)


def test_vehicle_cost_dominates_the_distance() -> None:
    """The fixed cost exceeds the scaled distance of the one-request-per-vehicle plan."""
    data = read_lilim_data(SMALL)
    single = check_solution(data, [[p, d] for p, d in data.pairs])
    assert vehicle_cost(data) >= 1000 * single.distance
