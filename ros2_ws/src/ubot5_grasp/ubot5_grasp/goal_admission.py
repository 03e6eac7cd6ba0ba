"""Which grasp goal runs, ROS-free: one at a time, second goals rejected or preempting.

The grasp action server calls this from its goal, accepted and execute callbacks, which run
on different threads of a multi-threaded executor: a second goal can be admitted before the
first one's execute callback has started, so goals are counted when they are admitted, not
when they start. Under "reject" a goal is refused while any admitted goal is unfinished;
under "preempt" every goal is admitted, the goal accepted last is the one that should run,
and a running goal that is not the newest is preempted (it winds down, then the next one
starts; a goal preempted before it started is preempted at once).

Goals are opaque handles compared by identity. Not thread-safe: the caller holds one lock
around every call (the node's, which also guards the grasp machine).
"""

from __future__ import annotations

POLICIES = ("reject", "preempt")


class GoalAdmissionError(ValueError):
    """An unknown second-goal policy, or a call out of order."""


class GoalAdmission:
    def __init__(self, policy: str = "reject"):
        if policy not in POLICIES:
            raise GoalAdmissionError(f"second_goal_policy must be one of {POLICIES}, got "
                                     f"{policy!r}")
        self.policy = policy
        self._unfinished = 0  # admitted goals that have not finished
        self._newest = None  # the goal accepted last
        self._active = None  # the goal running now

    def admit(self) -> bool:
        """A new goal arrives: True to accept it (it then counts as unfinished)."""
        if self._unfinished and self.policy == "reject":
            return False
        self._unfinished += 1
        return True

    def accepted(self, goal) -> None:
        """The goal admitted last has its handle: it is the newest."""
        self._newest = goal

    def start(self, goal) -> bool:
        """True when `goal` may run now (no other goal is running); it is then the active one."""
        if self._active is None:
            self._active = goal
            return True
        return self._active is goal

    def preempted(self, goal) -> bool:
        """True when the running `goal` should wind down: a newer goal was accepted."""
        return goal is self._active and self._newest is not goal

    def finished(self, goal) -> None:
        """`goal`'s execution is over (success, failure, cancel or preemption)."""
        if self._unfinished <= 0:
            raise GoalAdmissionError("finished() without an admitted goal")
        self._unfinished -= 1
        if self._active is goal:
            self._active = None

    @property
    def running(self) -> bool:
        """A goal is executing now."""
        return self._active is not None

    @property
    def unfinished(self) -> int:
        return self._unfinished
