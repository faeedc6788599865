"""Running plans: the executor protocol, the in-process executor and :func:`run_plans`.

An ensemble plan is cut into *tasks*, each a block of consecutive rollout ids, and an
:class:`Executor` runs :func:`gearmj.sim.kernel.simulate_group` on every task.  Results are
joined per plan in rollout order (:func:`gearmj.sim.runs.assemble`), so they are
bit-identical for any executor, any number of workers and any task size.

* :class:`Executor` is the protocol: how many rollouts a task holds, how to describe where a
  plan ran, and how to run a list of tasks (with progress and Ctrl-C).
* :class:`InProcessExecutor` runs the tasks one after another in this process, each on
  ``mujoco.rollout``'s thread pool; it is the default of every front-end.
* Other executors live above the simulation layer and implement the same protocol
  (:class:`gearmj.execution.dask_cluster.DaskExecutor`: tasks on a ``dask.distributed``
  cluster); the command line picks one (:mod:`gearmj.cli.scheduler`) and hands it down.

:func:`run_plans` submits several plans together (e.g. the points of a sweep), so that a
cluster runs them side by side, and returns their runs in the order given.  Every front-end
(:func:`gearmj.sim.ensemble.run_ensemble`, :func:`gearmj.sim.loaded.run_loaded`,
...) is a plan followed by this call.
"""

from __future__ import annotations

import abc
import dataclasses
import time
from collections.abc import Callable, Sequence

from gearmj.sim.config import Progress
from gearmj.sim.kernel import simulate_group
from gearmj.sim.plan import EnsemblePlan, GroupResult, MonteCarloRun
from gearmj.sim.runs import assemble

__all__ = ["Task", "Outcome", "Executor", "InProcessExecutor", "make_tasks", "run_plans"]


@dataclasses.dataclass(frozen=True, eq=False)
class Task:
    """One unit of work: rollouts ``ids`` of ``plan``."""

    plan: EnsemblePlan
    ids: range

    @property
    def steps(self) -> int:
        """Simulated steps of the task."""
        return len(self.ids) * self.plan.n_steps


@dataclasses.dataclass(frozen=True, eq=False)
class Outcome:
    """Results of :meth:`Executor.execute`, in task order (``None``: not finished)."""

    results: list[GroupResult | None]
    interrupted: bool


class Executor(abc.ABC):
    """Runs :func:`gearmj.sim.kernel.simulate_group` on a list of tasks."""

    @abc.abstractmethod
    def task_rollouts(self, plan: EnsemblePlan) -> int:
        """Rollouts per task for ``plan`` (does not change the numbers)."""

    @abc.abstractmethod
    def describe(self, plan: EnsemblePlan) -> dict:
        """What runs ``plan``'s tasks: ``executor`` (a name) and ``threads`` (how many
        rollouts advance at once), plus executor-specific counts."""

    @abc.abstractmethod
    def execute(self, tasks: Sequence[Task], *,
                progress: Callable[[int], None] | None = None) -> Outcome:
        """Run ``tasks``; ``progress(steps_done)`` as work finishes.

        A Ctrl-C (KeyboardInterrupt) stops the work and returns what finished, with
        ``interrupted`` set; any other error of a task is raised.
        """


class InProcessExecutor(Executor):
    """Tasks one after another in this process, on ``threads`` MjData each.

    Parameters
    ----------
    threads : int, optional
        Threads of ``mujoco.rollout`` (default: the plan's ``config.n_threads``).
    """

    def __init__(self, threads: int | None = None) -> None:
        self.threads = threads

    def describe(self, plan: EnsemblePlan) -> dict:
        """``{"executor": "in_process", "threads": ...}`` (``mujoco.rollout`` threads)."""
        return {"executor": "in_process", "threads": int(self.threads or plan.config.n_threads)}

    def task_rollouts(self, plan: EnsemblePlan) -> int:
        """The plan's ``config.group``, else twice the thread count."""
        return plan.config.group or 2 * (self.threads or plan.config.n_threads)

    def execute(self, tasks: Sequence[Task], *,
                progress: Callable[[int], None] | None = None) -> Outcome:
        results: list[GroupResult | None] = [None] * len(tasks)
        done = 0
        try:
            for k, task in enumerate(tasks):
                hook = None if progress is None else (lambda s, d=done: progress(d + s))
                results[k] = simulate_group(task.plan, task.ids, threads=self.threads,
                                            progress=hook)
                done += task.steps
        except KeyboardInterrupt:
            return Outcome(results, True)
        return Outcome(results, False)


def make_tasks(plans: Sequence[EnsemblePlan], executor: Executor) -> list[Task]:
    """Cut every plan into blocks of ``executor.task_rollouts(plan)`` rollouts, plan by plan."""
    tasks = []
    for plan in plans:
        size = max(1, int(executor.task_rollouts(plan)))
        tasks += [Task(plan, range(g0, min(g0 + size, plan.rollouts)))
                  for g0 in range(0, plan.rollouts, size)]
    return tasks


def run_plans(plans: Sequence[EnsemblePlan], *, executor: Executor | None = None,
              progress: Progress | None = None) -> list[MonteCarloRun]:
    """Run several ensembles together and return their runs in the order of ``plans``.

    Parameters
    ----------
    plans : sequence of EnsemblePlan
        From :func:`gearmj.sim.ensemble.plan_ensemble`.
    executor : Executor, optional
        Where to run (default :class:`InProcessExecutor`).
    progress : callable, optional
        ``progress(done_steps, total_steps)`` over all plans.

    Returns
    -------
    list of MonteCarloRun
        One per plan (:class:`gearmj.sim.runs.LoadedRun` for a loaded plan).  With a single
        plan ``elapsed_s`` is the wall time of the run; with several it is the plan's own
        compute time (the sum of its tasks' wall times), since they overlap.

    Raises
    ------
    KeyboardInterrupt
        When Ctrl-C came before every plan had finished at least its first task; otherwise
        the runs keep their finished leading rollouts and are flagged ``interrupted``.
    ValueError
        When ``plans`` is empty.
    """
    if not plans:
        raise ValueError("no ensemble plans to run")
    ex = executor if executor is not None else InProcessExecutor()
    per_plan = [make_tasks([plan], ex) for plan in plans]
    tasks = [t for ts in per_plan for t in ts]
    total = sum(p.total_steps for p in plans)
    hook = None if progress is None else (lambda done: progress(done, total))
    start = time.perf_counter()
    outcome = ex.execute(tasks, progress=hook)
    wall = time.perf_counter() - start
    runs, first = [], 0
    for plan, ts in zip(plans, per_plan):
        mine, first = outcome.results[first:first + len(ts)], first + len(ts)
        parts = []
        for r in mine:  # the leading finished groups, in rollout order
            if r is None:
                break
            parts.append(r)
        if not parts:
            raise KeyboardInterrupt
        elapsed = wall if len(plans) == 1 else sum(p.wall_s for p in parts)
        run = assemble(plan, parts, elapsed, len(parts) < len(mine))
        runs.append(dataclasses.replace(run, execution=ex.describe(plan)))
    return runs
