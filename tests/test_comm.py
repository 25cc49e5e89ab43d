"""The communication model: spec strings, links, losses, delays, partitions."""

from __future__ import annotations

import numpy as np
import pytest

from mrta.comm import (
    CommSpec,
    Network,
    Partition,
    components,
    graph_diameter,
    message_bytes,
    parse_comm,
    partitions_from_dict,
)
from mrta.errors import InputError

PAPER = [(0.0, 0.0), (5.0, 0.0), (0.0, 4.0)]
IDS = ["r0", "r1", "r2"]


def test_parse_spec_string() -> None:
    """The CLI spec string sets every field; 'full' and '' are the default."""
    spec = parse_comm("range=6,loss=0.1,delay=1,seed=3,round=0.5")
    assert (spec.range_m, spec.loss, spec.delay, spec.seed, spec.round_s) == (6, 0.1, 1, 3, 0.5)
    assert parse_comm("full").is_full and parse_comm("").is_full and parse_comm(None).is_full
    assert not spec.is_full
    assert parse_comm(spec.describe()) == spec


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("range=-1", "range must be a positive"),
        ("loss=1", r"loss must lie in \[0, 1\)"),
        ("delay=0.5", "not a whole number"),
        ("speed=3", "unknown key 'speed'"),
        ("range=3,range=4", "given twice"),
        ("range", "write key=value"),
        ("loss=abc", "is not a number"),
    ],
)
def test_bad_spec_names_the_problem(text: str, words: str) -> None:
    """A bad spec string is refused with a message naming the fault."""
    with pytest.raises(InputError, match=words):
        parse_comm(text)


def test_range_gives_a_line_graph_on_the_paper_starts() -> None:
    """Range 6 m links r0-r1 (5 m) and r0-r2 (4 m) but not r1-r2 (6.4 m): D = 2."""
    net = Network("range=6", IDS, PAPER)
    adj = net.adjacency()
    assert adj.tolist() == [[False, True, True], [True, False, False], [True, False, False]]
    assert net.diameter() == 2
    assert Network(None, IDS, PAPER).diameter() == 1
    lonely = Network("range=4.5", IDS, PAPER)
    assert components(lonely.adjacency()) == [[0, 2], [1]]


def test_broadcast_reaches_neighbours_only_and_counts_bytes() -> None:
    """A broadcast is one directed message per neighbour; bytes are its JSON size."""
    net = Network("range=6", IDS, PAPER)
    msg = {"type": "x", "from": 1}
    net.send(0, 0.0, [[], [msg], []])
    assert net.num_messages == 1 and net.num_bytes == message_bytes(msg)
    inbox = net.deliver(1)
    assert inbox == [[msg], [], []]
    assert net.deliver(2) == [[], [], []]


def test_delay_holds_messages_back() -> None:
    """With delay=2 a message sent in round 0 arrives in round 3, not before."""
    net = Network("delay=2", IDS, PAPER)
    net.send(0, 0.0, [[{"a": 1}], [], []])
    assert net.deliver(1) == [[], [], []] and net.deliver(2) == [[], [], []]
    assert net.deliver(3)[1] == [{"a": 1}]


def test_loss_is_seeded_and_near_its_rate() -> None:
    """loss=0.3 drops about 30 % of directed messages; the same seed drops the same ones."""

    def run(seed: int) -> list[int]:
        net = Network(f"loss=0.3,seed={seed}", IDS, PAPER)
        got = []
        for r in range(400):
            net.send(r, float(r), [[{"r": r}], [], []])
            got.append(len(net.deliver(r + 1)[1]))
        return got

    a = run(3)
    assert a == run(3) and a != run(4)
    assert 0.22 < 1 - np.mean(a) < 0.38


def test_partition_splits_groups_while_it_holds() -> None:
    """From 'from' to 'to' robots of different groups do not hear each other."""
    parts = partitions_from_dict([{"from": 2, "to": 5, "groups": [["r0"], ["r1", "r2"]]}], IDS)
    net = Network(CommSpec(partitions=parts), IDS, PAPER)
    assert net.adjacency(1.0).sum() == 6
    split = net.adjacency(2.0)
    assert not split[0, 1] and not split[0, 2] and split[1, 2]
    assert net.adjacency(5.0).sum() == 6


def test_unnamed_robots_form_their_own_group() -> None:
    """A robot named in no group hears only the other unnamed robots."""
    part = Partition(0, 10, (("r0",),))
    net = Network(CommSpec(partitions=(part,)), IDS, PAPER)
    assert net.adjacency(0.0).tolist()[1] == [False, False, True]


@pytest.mark.parametrize(
    ("data", "words"),
    [
        ({"from": 0, "groups": []}, "missing field 'to'"),
        ({"from": 3, "to": 1, "groups": [["r0"]]}, "lies before"),
        ({"from": 0, "to": 1, "groups": [["r0"], ["r0"]]}, "in two groups"),
        ({"from": 0, "to": 1, "groups": [["r9"]]}, "unknown robot 'r9'"),
        ({"from": 0, "to": 1, "groups": "r0"}, "list of lists"),
    ],
)
def test_bad_partitions_are_refused(data: dict[str, object], words: str) -> None:
    """A malformed partition names its entry and fault."""
    with pytest.raises(InputError, match=words):
        partitions_from_dict([data], IDS)


def test_diameter_of_a_path_and_of_isolated_robots() -> None:
    """A 4-robot path has diameter 3; isolated robots have 0."""
    adj = np.zeros((4, 4), bool)
    for a, b in ((0, 1), (1, 2), (2, 3)):
        adj[a, b] = adj[b, a] = True
    assert graph_diameter(adj) == 3
    assert graph_diameter(np.zeros((3, 3), bool)) == 0
