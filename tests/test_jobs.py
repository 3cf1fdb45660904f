"""The local job runner: results in job order, progress in jobs or in their units."""

from __future__ import annotations

from skillsim.jobs import map_jobs


def _double(value: int) -> int:
    return 2 * value


def test_progress_counts_the_units_of_the_finished_jobs():
    seen: list[tuple[int, int]] = []
    progress = lambda done, total: seen.append((done, total))  # noqa: E731
    out = map_jobs(_double, [1, 2, 3], workers=1, progress=progress, sizes=[2, 1, 4])
    assert out == [2, 4, 6]
    assert seen == [(2, 7), (3, 7), (7, 7)]


def test_results_keep_the_job_order_across_processes():
    seen: list[tuple[int, int]] = []
    progress = lambda done, total: seen.append((done, total))  # noqa: E731
    assert map_jobs(_double, list(range(6)), workers=2, progress=progress) == [0, 2, 4, 6, 8, 10]
    assert [done for done, _ in seen] == [1, 2, 3, 4, 5, 6]
