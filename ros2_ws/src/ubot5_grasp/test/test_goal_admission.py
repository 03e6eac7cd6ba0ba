"""Which grasp goal runs: second goals rejected or preempting, counted from admission."""

import pytest
from ubot5_grasp.goal_admission import GoalAdmission, GoalAdmissionError


class Goal:
    """A stand-in goal handle (compared by identity)."""


def test_reject_refuses_a_second_goal_admitted_before_the_first_started():
    goals = GoalAdmission("reject")
    first = Goal()
    assert goals.admit()
    goals.accepted(first)
    assert not goals.running  # its execute callback has not run yet ...
    assert not goals.admit()  # ... and a second goal is refused all the same
    assert goals.start(first) and goals.running
    assert not goals.preempted(first)
    assert not goals.admit()
    goals.finished(first)
    assert not goals.running and goals.unfinished == 0
    assert goals.admit()  # the next one after it


def test_preempt_winds_the_running_goal_down_and_starts_the_newest_after_it():
    goals = GoalAdmission("preempt")
    first, second = Goal(), Goal()
    assert goals.admit()
    goals.accepted(first)
    assert goals.start(first)
    assert goals.admit()
    goals.accepted(second)
    assert goals.preempted(first) and not goals.preempted(second)
    assert not goals.start(second)  # waits for the first to wind down
    goals.finished(first)
    assert goals.start(second) and not goals.preempted(second)
    goals.finished(second)
    assert goals.unfinished == 0 and not goals.running


def test_a_goal_overtaken_before_it_started_is_preempted_at_once():
    goals = GoalAdmission("preempt")
    first, second, third = Goal(), Goal(), Goal()
    for goal in (first, second, third):
        assert goals.admit()
        goals.accepted(goal)
        if goal is first:
            assert goals.start(first)
    goals.finished(first)
    assert goals.start(second) and goals.preempted(second)
    goals.finished(second)
    assert goals.start(third) and not goals.preempted(third)


def test_bad_policy_and_unbalanced_finish_are_refused():
    with pytest.raises(GoalAdmissionError, match="reject"):
        GoalAdmission("queue")
    with pytest.raises(GoalAdmissionError):
        GoalAdmission().finished(Goal())
