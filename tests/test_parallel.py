"""rise_arm._parallel: results in task order, progress, and a failed task named in one error."""

import os
import time

import pytest

from rise_arm._parallel import fan_out, named
from rise_arm.errors import ConfigError, RiseArmError, SimulationError, TrajectoryError


def _square_after(x, delay):
    """``(x², pid)`` after sleeping ``delay`` [s]: later tasks may finish first."""
    time.sleep(delay)
    return x * x, os.getpid()


def _fails_on(x, bad, error, folder=None):
    """``x``, or ``error`` raised when ``x == bad``; writes a file named ``x`` into ``folder`` when it runs."""
    if folder is not None:
        (folder / str(x)).write_text("ran")
    if x == bad:
        raise error
    time.sleep(0.2)
    return x


@pytest.mark.parametrize("jobs", [1, 2])
def test_fan_out_returns_results_in_task_order(jobs):
    """Whatever order the tasks finish in, result i is task i's, and progress is called once a task."""
    tasks = [(x, 0.3 if x == 0 else 0.0) for x in range(6)]
    ticks = []
    results = fan_out(_square_after, tasks, jobs=jobs, progress=lambda: ticks.append(1))
    assert [r[0] for r in results] == [0, 1, 4, 9, 16, 25] and len(ticks) == 6
    pids = {r[1] for r in results}
    assert (pids == {os.getpid()}) if jobs == 1 else (os.getpid() not in pids)


def test_fan_out_of_no_task_is_empty():
    """No task, no result, with any number of jobs."""
    assert fan_out(_square_after, [], jobs=None) == [] and fan_out(_square_after, [], jobs=4) == []


def test_fan_out_uses_no_more_processes_than_tasks():
    """One task with many jobs runs in this process: jobs are capped at the task count."""
    assert fan_out(_square_after, [(3, 0.0)], jobs=8) == [(9, os.getpid())]


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_failed_task_is_named_keeping_a_rise_arm_error_class(jobs):
    """A RiseArmError from a task comes back as its own class, its message led by the task's label."""
    error = TrajectoryError("joint 'a' leaves its limit", joint="a", t=0.5, value=2.0, limit=1.0)
    tasks = [(x, 1, error) for x in range(3)]
    with pytest.raises(TrajectoryError, match=r"^seed 1: joint 'a' leaves its limit$") as caught:
        fan_out(_fails_on, tasks, jobs=jobs, label=lambda task: f"seed {task[0]}")
    assert (caught.value.joint, caught.value.t, caught.value.value, caught.value.limit) == ("a", 0.5, 2.0, 1.0)
    assert caught.value.__cause__ is None and caught.value.__suppress_context__


@pytest.mark.parametrize("jobs", [1, 2])
def test_another_error_becomes_a_simulation_error(jobs):
    """An exception of another kind is a SimulationError naming the task, the kind and the message."""
    with pytest.raises(SimulationError, match=r"^\(2, 2, ZeroDivisionError\('x'\)\): ZeroDivisionError: x$"):
        fan_out(_fails_on, [(x, 2, ZeroDivisionError("x")) for x in range(3)], jobs=jobs)


def test_a_failure_cancels_the_tasks_not_started(tmp_path):
    """After a task fails, the tasks still queued never run."""
    tasks = [(x, 0, ValueError("bad"), tmp_path) for x in range(12)]
    with pytest.raises(SimulationError, match=r"ValueError: bad$"):
        fan_out(_fails_on, tasks, jobs=2, label=str)
    ran = {int(p.name) for p in tmp_path.iterdir()}
    assert 0 in ran and len(ran) < len(tasks)


def test_named_keeps_the_class_and_details():
    """named() leads the message with the name, keeps a RiseArmError's class and details, wraps the rest."""
    kept = named(ConfigError("bad key", value=3), "point 4")
    assert type(kept) is ConfigError and str(kept) == "point 4: bad key" and kept.value == 3 and kept.joint is None
    wrapped = named(KeyError("q"), "point 4")
    assert type(wrapped) is SimulationError and str(wrapped) == "point 4: KeyError: 'q'"
    assert isinstance(named(RiseArmError("x"), "a"), RiseArmError)


def _span(delay):
    """``(start, end, pid)`` of a sleep of ``delay`` [s]."""
    start = time.time()
    time.sleep(delay)
    return start, time.time(), os.getpid()


@pytest.mark.parametrize("jobs", [1, 2])
def test_meanwhile_runs_once_here_while_the_workers_run(jobs):
    """meanwhile is called once in this process: during the tasks with workers, before them with one job."""
    calls = []
    results = fan_out(_span, [(0.5,), (0.5,)], jobs=jobs, meanwhile=lambda: calls.append((time.time(), os.getpid())))
    assert len(calls) == 1 and calls[0][1] == os.getpid()
    if jobs == 1:
        assert calls[0][0] <= min(start for start, _, _ in results)
    else:
        assert calls[0][0] < min(end for _, end, _ in results) and os.getpid() not in {r[2] for r in results}


def test_what_meanwhile_raises_propagates():
    """An error of meanwhile reaches the caller as it is, after the running tasks."""

    def fails():
        raise ConfigError("meanwhile failed")

    with pytest.raises(ConfigError, match="meanwhile failed"):
        fan_out(_span, [(0.1,)] * 4, jobs=2, meanwhile=fails)
