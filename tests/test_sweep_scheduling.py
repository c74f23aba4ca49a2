"""The order in which a sweep solves its points (``ollie_mb.sweep.core._solve_all`` with ``grid.seeds`` and
``grid.pick``), driven by a fake executor: no solves.  The expected orders follow from the documented rule
(docs/commands.md, ``sweep``; ``grid.pick``): the first point nearest the schedule's own values, then the frontier grows
outward, each point warm-started from its nearest solved neighbour; a failed first point is followed by cold tries
next to it; a point whose worker died is solved once more."""

from __future__ import annotations


import pytest

from ollie_mb.sweep import Item, core, make_points, scaled_coords


class FakeExecutor:
    """Solves instantly: ``outcome(point, attempt)`` is True (solved), False (not solved) or "lost" (worker died)."""

    def __init__(self, capacity: int, outcome):
        self.cap, self.outcome = capacity, outcome
        self.queue, self.log, self.attempts = [], [], {}
        self.closed = self.terminated = False

    def capacity(self):
        return self.cap

    def describe(self):
        return "fake"

    def submit(self, item, task):
        self.log.append((item.point["h"], None if task["warm_from"] is None else task["warm_from"]["h"]))
        self.queue.append(item)

    def poll(self, timeout=0.5):
        done, self.queue = self.queue[:1], self.queue[1:]  # one at a time, in submission order
        out = []
        for it in done:
            n = self.attempts[it.index] = self.attempts.get(it.index, 0) + 1
            r = self.outcome(it.point["h"], n)
            if r == "lost":
                out.append((it, None, "the worker died", True))
            else:
                out.append((it, {"ok": r}, None, False))
        return out

    def close(self):
        self.closed = True

    def terminate(self):
        self.terminated = True


@pytest.fixture
def run(monkeypatch, tmp_path):
    monkeypatch.setattr(core, "_task", lambda it, nb, solver, sch0: {"warm_from": nb.point if nb is not None else None})
    monkeypatch.setattr(core, "_write_result", lambda it, result: {"success": result["ok"], "why": "fake"})

    def go(values, outcome, capacity=1, anchor=None, warm=True):
        pts = make_points(["h"], [values])
        items = [Item(i, p, c, dict(p), tmp_path / f"h={p['h']}") for i, (p, c) in enumerate(zip(pts, scaled_coords(pts)))]
        ex = FakeExecutor(capacity, outcome)
        said = []
        core._solve_all(items, ex, warm, None, said.append, lambda: None, anchor, None, None)
        assert not ex.closed and not ex.terminated  # run_sweep closes it, while the figures are drawn
        assert all(it.state == "done" for it in items)
        return ex.log, items, said
    return go


def test_frontier_grows_outward_from_the_schedule_value(run):
    log, items, _ = run([0.1, 0.2, 0.3, 0.4, 0.5], lambda h, n: True, anchor={"h": 0.3})
    assert log == [(0.3, None), (0.2, 0.3), (0.4, 0.3), (0.1, 0.2), (0.5, 0.4)]
    assert all(it.success for it in items)


def test_without_an_anchor_the_middle_point_is_first(run):
    log, _, _ = run([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7], lambda h, n: True)
    assert log[0] == (0.4, None) and len(log) == 7
    assert all(nb is not None for _, nb in log[1:])  # every later point warm from a solved neighbour


def test_a_failed_first_point_is_followed_by_cold_tries_beside_it(run):
    log, items, _ = run([0.1, 0.2, 0.3, 0.4, 0.5], lambda h, n: h != 0.3, anchor={"h": 0.3})
    assert log[:2] == [(0.3, None), (0.2, None)]  # nothing solved yet: the next try is cold, next to the failure
    assert log[2:] == [(0.1, 0.2), (0.4, 0.2), (0.5, 0.4)]
    assert [it.success for it in items] == [True, True, False, True, True]


def test_cold_sweep_never_warm_starts(run):
    log, _, _ = run([0.1, 0.2, 0.3], lambda h, n: True, warm=False)
    assert all(nb is None for _, nb in log) and sorted(h for h, _ in log) == [0.1, 0.2, 0.3]


def test_a_lost_worker_is_retried_once_then_reported(run):
    log, items, said = run([0.1, 0.2, 0.3], lambda h, n: "lost" if h == 0.1 else True, anchor={"h": 0.2})
    assert [h for h, _ in log].count(0.1) == 2  # solved again once, then a row saying why
    lost = next(it for it in items if it.point["h"] == 0.1)
    assert not lost.success and lost.row["why"] == "the worker died"
    assert any("solving it again" in s for s in said)
    log2, items2, _ = run([0.1, 0.2, 0.3], lambda h, n: "lost" if (h == 0.1 and n == 1) else True, anchor={"h": 0.2})
    assert all(it.success for it in items2)


def test_several_processes_start_from_spread_seeds(run):
    """With capacity 4 (more than 3 processes) two seeds start cold, far apart, before any warm start."""
    log, _, _ = run([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9], lambda h, n: True, capacity=4, anchor={"h": 0.1})
    assert log[0] == (0.1, None) and log[1] == (0.9, None)
    assert all(nb is not None for _, nb in log[2:])
