"""Run episodes in parallel worker processes and yield their result lines as they finish.

A small pool of our own rather than multiprocessing.Pool or ProcessPoolExecutor: each worker
runs one episode at a time over its own pipe, so when a worker dies (a segfault in a native
library, the OOM killer) the parent knows exactly which episode it was running, writes that
episode's error line and starts a fresh worker; the standard pools either hang or fail every
pending task. Workers are started with 'spawn' (numba, open3d and rerun hold threads that a
fork would copy half-alive) and ignore Ctrl-C: the parent decides, stops them and exits.
"""

from __future__ import annotations

import multiprocessing as mp
import signal
from collections.abc import Iterator, Sequence
from multiprocessing.connection import wait

from app.eval_worker import EvalOptions, error_line, evaluate_episode
from effinav.episodes.model import ObjectNavEpisode


def _worker_main(conn) -> None:
    """Run the episodes the parent sends until it sends None, or goes away."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        while (task := conn.recv()) is not None:
            conn.send(evaluate_episode(*task))
    except (EOFError, BrokenPipeError, ConnectionResetError):
        return


class _Worker:
    def __init__(self, ctx) -> None:
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_worker_main, args=(child,), daemon=True)
        self.process.start()
        child.close()
        self.episode: ObjectNavEpisode | None = None

    def give(self, episode: ObjectNavEpisode, options: EvalOptions) -> None:
        """Hand over an episode; a worker that died meanwhile is found by the wait loop,
        which writes this episode's error line."""
        self.episode = episode
        try:
            self.conn.send((episode, options))
        except OSError:
            pass

    def stop(self, kill: bool = False) -> None:
        if kill:
            self.process.terminate()
        else:
            try:
                self.conn.send(None)
            except OSError:
                pass
        self.process.join(timeout=10)
        self.conn.close()


def run_local(episodes: Sequence[ObjectNavEpisode], options: EvalOptions,
              workers: int) -> Iterator[dict]:
    """Result lines of ``episodes``, in the order they finish, from ``workers`` processes."""
    if workers < 1:
        raise ValueError(f"--workers must be at least 1, got {workers}")
    ctx = mp.get_context("spawn")
    todo = list(reversed(episodes))
    pool = [_Worker(ctx) for _ in range(min(workers, len(todo)))]
    try:
        for worker in pool:
            worker.give(todo.pop(), options)
        while any(w.episode is not None for w in pool):
            waiting = {}
            for w in pool:
                if w.episode is not None:
                    waiting[w.conn] = waiting[w.process.sentinel] = w
            done: set[int] = set()
            for ready in wait(list(waiting)):
                worker = waiting[ready]
                if id(worker) in done:
                    continue
                line = _result(worker)
                if line is None and worker.process.is_alive():
                    continue
                done.add(id(worker))
                if line is None:
                    line = error_line(worker.episode, "the worker process died (exit code "
                                      f"{worker.process.exitcode}) while running this episode",
                                      options)
                    worker.stop(kill=True)
                    pool.remove(worker)
                    if todo:
                        worker = _Worker(ctx)
                        pool.append(worker)
                worker.episode = None
                yield line
                if todo:
                    worker.give(todo.pop(), options)
    except BaseException:
        for worker in pool:
            worker.stop(kill=True)
        raise
    for worker in pool:
        worker.stop()


def _result(worker: _Worker) -> dict | None:
    """The worker's result line, or None when it has none (it died, or nothing came yet)."""
    try:
        return worker.conn.recv() if worker.conn.poll() else None
    except (EOFError, OSError):
        return None
