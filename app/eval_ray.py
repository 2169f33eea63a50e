"""Spread episodes over an existing Ray cluster; same result lines as the local pool.

Ray is the optional ``ray`` extra, imported only here and only when ``--ray`` is given. Each
episode is one task (``evaluate_episode``, one CPU); at most ``workers`` run at a time (every
CPU of the cluster when None), and the parent yields each line as ``ray.wait`` reports it
done, so results.jsonl fills as the tasks finish. A task that Ray cannot finish (its worker
crashed, its node went away) becomes that episode's error line. Cluster nodes need effinav
installed at the same version, and recordings are written on the node that ran the episode
(put the output folder on a shared filesystem to collect them).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

from app.eval_worker import EvalOptions, error_line, evaluate_episode
from effinav.episodes.model import ObjectNavEpisode


class MissingExtraError(ValueError):
    """An optional extra is not installed: a one-line "install it" error, not a traceback
    (the CLI prints ValueErrors as user errors)."""


def run_ray(episodes: Sequence[ObjectNavEpisode], options: EvalOptions, address: str,
            workers: int | None = None) -> Iterator[dict]:
    """Result lines of ``episodes`` from the Ray cluster at ``address``, as they finish."""
    try:
        import ray
    except ImportError:
        raise MissingExtraError(
            "--ray needs the optional 'ray' extra: pip install 'effinav[ray]'"
        ) from None
    ray.init(address=address, log_to_driver=False)
    try:
        limit = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        task = ray.remote(num_cpus=1, max_retries=0)(evaluate_episode)
        shared = ray.put(options)
        todo = list(reversed(episodes))
        pending: dict = {}
        while todo or pending:
            while todo and len(pending) < limit:
                episode = todo.pop()
                pending[task.remote(episode, shared)] = episode
            (ref,), _ = ray.wait(list(pending), num_returns=1)
            episode = pending.pop(ref)
            try:
                line = ray.get(ref)
            except ray.exceptions.RayError as exc:
                line = error_line(episode, f"Ray could not run this episode: "
                                           f"{type(exc).__name__}: {exc}", options)
            yield line
    finally:
        ray.shutdown()
