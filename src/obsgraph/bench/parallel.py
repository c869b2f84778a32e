"""Running a benchmark's houses (scenes) in parallel: local worker processes or Ray tasks.

Every benchmark runner does its work one house (or scene) at a time, and each house's records
depend only on that house: its tour, graph, questions and episodes are made from its seed, and
the reasoner is made for it. So the houses can run anywhere, in any order, and write their
records into the same run folder; the result is the same as a sequential run. The run folder
stays claimed by the parent process for the whole run (:meth:`ResultStore.lock`), its workers
only write records, and a run stopped anywhere resumes where it stopped, sequentially or not.

A worker cannot be handed the runner itself: its reasoner and graph factories are closures over
the command line's settings. It is handed a *rebuild* function instead, a picklable callable
(for the CLI, ``functools.partial`` of a module-level builder and the parsed arguments) that
makes the same runner again in the worker; each worker process builds it once and keeps it for
the houses it runs (:func:`run_house_in_worker`).

- :class:`Workers` says where the houses run: ``n = 1`` and no Ray is the plain sequential loop;
  ``n > 1`` starts ``n`` local processes (``spawn``, so nothing of the parent's threads or models
  is inherited); ``ray`` runs each house as a Ray task on a local instance (``"local"``) or an
  existing cluster (its address), with ``cpus_per_task`` and ``gpus_per_task`` as the task's
  resources (``pip install obsgraph[ray]``).
- :func:`run_houses` runs the pending houses there and advances one progress bar as each house
  finishes.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import pickle
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

from tqdm import tqdm

from obsgraph.core.checks import check_int, check_real
from obsgraph.core.errors import BackendUnavailable, ConfigError

__all__ = ["HouseRunner", "RAY_LOCAL", "Workers", "run_house_in_worker", "run_houses"]

#: ``Workers.ray`` value that starts a Ray instance on this machine.
RAY_LOCAL = "local"


class HouseRunner(Protocol):
    """A benchmark runner that can do one house's pending work without claiming the folder."""

    def run_house(self, house: str, bar: tqdm | None = None) -> int:
        """Run every pending record of ``house`` (its seed or scene id), advancing ``bar`` by each
        record when given; returns how many were made."""
        ...


@dataclass(frozen=True, slots=True)
class Workers:
    """Where a benchmark's houses run.

    Attributes:
        n: local worker processes; 1 runs the houses one after the other in this process.
        ray: None for local processes, :data:`RAY_LOCAL` for a Ray instance started on this
            machine, or the address of an existing Ray cluster (``"auto"``, ``"ray://head:10001"``).
        cpus_per_task: CPUs a Ray task asks for.
        gpus_per_task: GPUs a Ray task asks for (e.g. 1 per Habitat worker); 0 for none.
    """

    n: int = 1
    ray: str | None = None
    cpus_per_task: float = 1.0
    gpus_per_task: float = 0.0

    def __post_init__(self) -> None:
        check_int("Workers", "n", self.n, at_least=1)
        if self.ray is not None and (not isinstance(self.ray, str) or not self.ray.strip()):
            raise ConfigError(f"Workers.ray must be None, {RAY_LOCAL!r} or a cluster address, got {self.ray!r}")
        if self.ray is not None and self.n != 1:
            raise ConfigError(
                "give either local workers (n > 1) or Ray, not both: Ray decides how many tasks run at once"
            )
        check_real("Workers", "cpus_per_task", self.cpus_per_task, low=0, low_open=True, finite=False)
        check_real("Workers", "gpus_per_task", self.gpus_per_task, low=0, finite=False)

    @property
    def sequential(self) -> bool:
        """Whether the houses run in this process, one after the other."""
        return self.n == 1 and self.ray is None


#: The runner a worker process built, by its rebuild function (one per process).
_WORKER_RUNNERS: dict[bytes, HouseRunner] = {}


def run_house_in_worker(rebuild: Callable[[], HouseRunner], house: str) -> int:
    """Worker side: run ``house`` on the runner ``rebuild`` makes, built once per process (the
    rebuild functions of one run pickle alike, so their pickles are the key)."""
    key = pickle.dumps(rebuild)
    runner = _WORKER_RUNNERS.get(key)
    if runner is None:
        runner = _WORKER_RUNNERS[key] = rebuild()
    return runner.run_house(house)


def run_houses(
    houses: Sequence[str],
    runner: HouseRunner,
    workers: Workers,
    rebuild: Callable[[], HouseRunner] | None,
    bar: tqdm,
) -> int:
    """Run the pending houses where ``workers`` says; returns how many records were made.

    Args:
        houses: the houses (seeds or scene ids) with pending work, in run order.
        runner: the runner itself, used when the run is sequential (it advances ``bar`` by each
            record; parallel runs advance it by each house's records as the house finishes).
        workers: where to run.
        rebuild: makes the same runner in a worker (picklable); needed unless sequential.
        bar: the run's progress bar, advanced by each house's records as it finishes.

    Raises:
        ConfigError: a parallel run without ``rebuild``.
        BackendUnavailable: Ray asked for but not installed.
    """
    made = 0
    if workers.sequential:
        for house in houses:
            bar.set_postfix(house=house)
            made += runner.run_house(house, bar)
        return made
    if rebuild is None:
        raise ConfigError("a parallel run needs a rebuild function that makes the runner again in each worker")
    if workers.ray is not None:
        return _run_on_ray(houses, workers, rebuild, bar)
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(max_workers=workers.n, mp_context=context) as pool:
        futures = {pool.submit(run_house_in_worker, rebuild, house): house for house in houses}
        for future in concurrent.futures.as_completed(futures):
            count = future.result()
            made += count
            bar.set_postfix(house=futures[future])
            bar.update(count)
    return made


def _run_on_ray(houses: Sequence[str], workers: Workers, rebuild: Callable[[], HouseRunner], bar: tqdm) -> int:
    try:
        import ray
    except ImportError as exc:
        raise BackendUnavailable("Ray", "ray", "--ray runs each house as a Ray task") from exc
    if not ray.is_initialized():
        if workers.ray == RAY_LOCAL:
            ray.init(include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=workers.ray, log_to_driver=False)
    task = ray.remote(num_cpus=workers.cpus_per_task, num_gpus=workers.gpus_per_task)(run_house_in_worker)
    pending = {task.remote(rebuild, house): house for house in houses}
    made = 0
    while pending:
        done, _ = ray.wait(list(pending), num_returns=1)
        for ref in done:
            count = int(ray.get(ref))
            made += count
            bar.set_postfix(house=pending.pop(ref))
            bar.update(count)
    return made
