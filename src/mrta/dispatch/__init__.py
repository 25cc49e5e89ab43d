"""Online dispatch: tasks that arrive while robots drive, robots that fail.

:class:`Dispatcher` holds the fleet state and the open tasks and re-plans on
every event; executors such as :class:`~mrta.dispatch.kinematic.KinematicFleet`
drive its plans and report what happened.
"""

from mrta.dispatch.dispatcher import POLICIES, Dispatcher, Stop, TaskTimes, Update
from mrta.dispatch.kinematic import KinematicFleet

__all__ = ["POLICIES", "Dispatcher", "KinematicFleet", "Stop", "TaskTimes", "Update"]
