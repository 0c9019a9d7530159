"""One fan-out of independent runs over worker processes, for every experiment that repeats runs."""

import os
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_EXCEPTION, ProcessPoolExecutor, wait

from .errors import RiseArmError, SimulationError

__all__ = ["fan_out", "named"]


def fan_out(
    function: Callable,
    tasks: Sequence[tuple],
    *,
    jobs: int | None = None,
    progress: Callable[[], None] | None = None,
    label: Callable[[tuple], str] = repr,
    meanwhile: Callable[[], None] | None = None,
) -> list:
    """``function(*task)`` for every task, over ``jobs`` processes; the results in task order.

    Args:
        function: A module-level function (it is pickled to the workers).
        tasks: The argument tuples.
        jobs: Worker processes; all cores by default; 1 runs in this process.
        progress: Called with no argument after each finished task.
        label: Names a task in an error message (``"seed 3"``).
        meanwhile: Called once with no argument in this process while the workers run, once every task
            is submitted (the workers are started then); with one job, before the tasks. What it raises
            propagates, the workers' tasks cancelled or finished first.

    Raises:
        RiseArmError: A task raised: the tasks not yet started are cancelled, the running
            ones finish, and the error names the task (``label``) and what went wrong, keeping
            the original error's class when it is a :class:`RiseArmError`.
    """
    jobs = min(jobs or os.cpu_count() or 1, len(tasks)) or 1
    results = [None] * len(tasks)
    if jobs == 1:
        meanwhile and meanwhile()
        for i, task in enumerate(tasks):
            results[i] = _call(function, task, label)
            progress and progress()
        return results
    from . import native

    native.library()  # resolved before the workers start, which inherit it: its notice, if any, shows once
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        index = {pool.submit(function, *task): i for i, task in enumerate(tasks)}
        pending = set(index)
        if meanwhile is not None:
            try:
                meanwhile()
            except BaseException:
                for future in pending:
                    future.cancel()
                raise
        while pending:
            done, pending = wait(pending, return_when=FIRST_EXCEPTION)
            for future in done:
                error = future.exception()
                if error is not None:
                    for other in pending:
                        other.cancel()
                    raise named(error, label(tasks[index[future]])) from None
                results[index[future]] = future.result()
                progress and progress()
    return results


def _call(function: Callable, task: tuple, label: Callable[[tuple], str]):
    try:
        return function(*task)
    except Exception as error:
        raise named(error, label(task)) from None


def named(error: BaseException, name: str) -> RiseArmError:
    """``error`` as a one-line RiseArmError that names the task it came from."""
    if isinstance(error, RiseArmError):
        details = {"joint": error.joint, "t": error.t, "value": error.value, "limit": error.limit}
        return type(error)(f"{name}: {error}", **details)
    return SimulationError(f"{name}: {type(error).__name__}: {error}")
