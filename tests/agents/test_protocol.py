"""Convergence detection and the small helpers every agent uses."""

from __future__ import annotations

from mrta.agents.protocol import Quiescence, as_bid, check_message, digest, stamps_merge


def test_digest_is_stable_and_sensitive() -> None:
    """Same tables, same checksum; one change, another."""
    assert digest([1, None], [2.5]) == digest([1, None], [2.5])
    assert digest([1, None], [2.5]) != digest([None, 1], [2.5])


def test_one_quiet_round_is_not_convergence() -> None:
    """Alone and quiet, an agent waits its patience before it settles."""
    q = Quiescence(0, 2, patience=3)
    q.stamp(0, 11, changed=True, pending=False)
    q.stamp(1, 11, changed=False, pending=False)
    assert not q.converged
    q.stamp(3, 11, changed=False, pending=False)
    assert q.converged


def test_convergence_needs_everyone_on_the_same_digest_after_the_last_change() -> None:
    """A neighbour's ack counts only with the same digest, settled, after our last change."""
    q = Quiescence(0, 3, patience=1)
    q.stamp(0, 5, changed=True, pending=False)
    q.merge([None, [0, 5, True], None])
    q.stamp(4, 5, changed=False, pending=False)
    assert not q.converged  # agent 1's ack is from round 0, not after our change
    q.merge([None, [2, 5, True], [3, 6, True]])
    q.stamp(5, 5, changed=False, pending=False)
    assert not q.converged  # agent 2 has another digest
    q.merge([None, None, [4, 5, True]])
    q.stamp(9, 5, changed=False, pending=False)
    assert q.converged
    assert q.known() == [0, 1, 2]


def test_pending_work_blocks_convergence() -> None:
    """An agent with work pending is not settled."""
    q = Quiescence(0, 1, patience=0)
    q.stamp(0, 1, changed=False, pending=True)
    assert not q.converged


def test_older_acks_do_not_replace_newer_ones() -> None:
    """Merging keeps the newest entry per agent."""
    q = Quiescence(0, 2)
    q.merge([None, [5, 1, True]])
    q.merge([None, [3, 2, False]])
    assert q.acks[1] == (5, 1, True)


def test_helpers() -> None:
    """Stamps merge by maximum, bids read as floats, messages filtered by type."""
    mine: list[int | None] = [4, None, 2]
    stamps_merge(mine, [9, 3, 1], skip=0)
    assert mine == [4, 3, 2]
    assert as_bid(None) is None and as_bid(3) == 3.0
    assert check_message({"type": "cbba"}, "cbba") and not check_message({"type": "x"}, "cbba")
