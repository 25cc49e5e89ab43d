"""Online dispatch: tasks that arrive while robots drive, robots that fail.

:class:`Dispatcher` holds the fleet state and the open tasks and re-plans on
every event; executors such as :class:`~mrta.dispatch.kinematic.KinematicFleet`
drive its plans and report what happened.

>>> from mrta.dispatch import Dispatcher, KinematicFleet
>>> from mrta.problem import Robot, Task
>>> d = Dispatcher([Robot("r0", (0, 0), speed=1.0)], policy="insertion")
>>> fleet = KinematicFleet(d)
>>> d.release(Task("t0", (3, 4), (3, 0)), 0.0).plan.route("r0")
('t0',)
>>> [e["type"] for e in fleet.advance_to(10.0)], d.status("r0")
(['pickup', 'dropoff'], 'idle')
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mrta._lazy import attach
from mrta.dispatch.policies import POLICIES

if TYPE_CHECKING:
    from mrta.dispatch.dispatcher import Dispatcher, Stop, Update
    from mrta.dispatch.kinematic import KinematicFleet
    from mrta.plan import TaskTimes

__getattr__, __dir__ = attach(
    __name__,
    {
        "mrta.dispatch.dispatcher": ["Dispatcher", "Stop", "Update"],
        "mrta.dispatch.kinematic": ["KinematicFleet"],
        "mrta.plan": ["TaskTimes"],
    },
)

__all__ = ["POLICIES", "Dispatcher", "KinematicFleet", "Stop", "TaskTimes", "Update"]
