"""Where chunks run: serial, a local process pool, or a Dask cluster, all behind the
``concurrent.futures.Executor`` interface."""

from __future__ import annotations

from concurrent.futures import Executor, Future, ProcessPoolExecutor

__all__ = ["SerialExecutor", "make_executor"]


class SerialExecutor(Executor):
    """Runs each task when submitted, in this process."""

    def submit(self, fn, *args, **kwargs):
        """Run ``fn(*args, **kwargs)`` now; a ``Future`` holding its result or exception."""
        fut = Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 - handed to the caller through the future
            fut.set_exception(exc)
        return fut


def make_executor(workers, scheduler):
    """(executor, client to close or None): Dask for a ``scheduler`` address or Client,
    serial for ``workers == 1``, else a process pool of ``workers``."""
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError as exc:
            raise ImportError("scale-out needs Dask: pip install 'tsmdob[dask]'") from exc
        client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
        return client.get_executor(), (None if isinstance(scheduler, Client) else client)
    if workers == 1:
        return SerialExecutor(), None
    # spawn, not fork: numba's parallel (OpenMP) layer in this process makes fork unsafe
    import multiprocessing

    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")), None
