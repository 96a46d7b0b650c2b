"""Where a sweep's jobs run: ``local`` (a pool of threads on this machine, each waiting on its
job's ``redundancy run`` process) or ``ray`` (each job a Ray task running the same job function,
so the same process and the same row, on any node of a Ray cluster).

Both call ``run(job, **kwargs)`` once per job and hand each row to ``on_row(job, row)`` on the
calling thread as the jobs end, so the sweep writes its table the same way either way. Ray is
an optional extra (``pip install 'redundancy[ray]'``); without it ``--engine ray`` is a
one-line error.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed

from ..errors import ConfigError

__all__ = ["ENGINES", "EngineSession", "check_engine", "run_jobs", "import_ray"]

#: the engines a sweep runs on
ENGINES = ("local", "ray")


def import_ray():
    """The ``ray`` module, or a one-line error saying which extra installs it."""
    try:
        import ray
    except ImportError:
        raise ConfigError(
            "Ray is not installed; install the extra: pip install 'redundancy[ray]' (or pip install 'ray>=2.9')",
            field="--engine",
        ) from None
    return ray


def check_engine(engine: str, address: str | None = None) -> None:
    """A one-line error for an unknown engine, an address without Ray, or Ray not installed."""
    if engine not in ENGINES:
        raise ConfigError(f"unknown engine {engine!r}; use one of {', '.join(ENGINES)}", field="--engine")
    if address is not None and engine != "ray":
        raise ConfigError("an address is for --engine ray", field="--address")
    if engine == "ray":
        import_ray()


def run_jobs(
    jobs: Sequence,
    run: Callable,
    kwargs: dict,
    *,
    on_row: Callable,
    failed: Callable,
    engine: str = "local",
    workers: int | None = None,
    address: str | None = None,
) -> None:
    """``on_row(job, run(job, **kwargs))`` for every job, as they end.

    ``local``: ``workers`` threads (default 1). ``ray``: one Ray task (1 CPU) per job, at most
    ``workers`` in flight (default: as many as the cluster runs); connects to ``address``
    (``auto``, ``host:port``, ``ray://host:10001``) or to the Ray already initialised in this
    process, else starts a local instance for the sweep and stops it after. A Ray task that
    dies gives the row ``failed(job, message)``. ``run`` and ``kwargs`` must pickle for Ray
    (a module-level function, paths, numbers)."""
    check_engine(engine, address)
    if engine == "local":
        _local(jobs, run, kwargs, on_row=on_row, workers=workers or 1)
    else:
        _ray(jobs, run, kwargs, on_row=on_row, failed=failed, workers=workers, address=address)


class EngineSession:
    """The engine held for a sweep: for ``ray`` with ``active``, connects (or starts a local Ray)
    at once, so an unreachable cluster fails before any file is written; leaving it stops a Ray
    this session started."""

    def __init__(self, engine: str, address: str | None = None, *, active: bool = True) -> None:
        check_engine(engine, address)
        self.ray = import_ray() if engine == "ray" and active else None
        self.started = self.ray is not None and _connect(self.ray, address)

    def __enter__(self) -> EngineSession:
        return self

    def __exit__(self, *exc) -> None:
        if self.started:
            self.ray.shutdown()
            self.started = False


def _local(jobs, run, kwargs, *, on_row, workers: int) -> None:
    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(run, job, **kwargs): job for job in jobs}
        try:
            for future in as_completed(futures):
                on_row(futures[future], future.result())
        except BaseException:
            for future in futures:
                future.cancel()
            raise


def _connect(ray, address: str | None) -> bool:
    """Initialise Ray unless it is; True when this call started it (and must stop it)."""
    if ray.is_initialized():
        return False
    options = {"include_dashboard": False, "logging_level": "warning", "configure_logging": True}
    try:
        ray.init(address=address, **options)
    except (ConnectionError, ValueError, RuntimeError) as exc:
        where = f"cannot connect to the Ray cluster at {address}" if address else "cannot start Ray"
        raise ConfigError(f"{where}: {' '.join(str(exc).split())[:300]}", field="--address") from None
    return True


def _ray(jobs, run, kwargs, *, on_row, failed, workers: int | None, address: str | None) -> None:
    ray = import_ray()
    started = _connect(ray, address)
    try:
        task = ray.remote(num_cpus=1)(run)
        waiting = list(jobs)
        running: dict = {}
        try:
            while waiting or running:
                while waiting and (workers is None or len(running) < workers):
                    job = waiting.pop(0)
                    running[task.remote(job, **kwargs)] = job
                done, _ = ray.wait(list(running), num_returns=1)
                for ref in done:
                    job = running.pop(ref)
                    try:
                        row = ray.get(ref)
                    except ray.exceptions.RayError as exc:
                        lines = [line for line in str(exc).splitlines() if line.strip()]
                        row = failed(job, f"ray: {type(exc).__name__}: {(lines or [''])[-1][:300]}")
                    on_row(job, row)
        except BaseException:
            for ref in running:  # the task's KeyboardInterrupt stops its job's process
                ray.cancel(ref)
            raise
    finally:
        if started:
            ray.shutdown()
