"""The editor's edit queue: one at a time, in arrival order, consecutive moves coalesced."""

from __future__ import annotations

import threading

from quadtraj.editor.edit_queue import Edit, EditQueue, Outcome


class Recorder:
    """An ``apply`` that records what ran, and can hold the worker until released."""

    def __init__(self) -> None:
        self.ran: list[tuple[str, dict]] = []
        self.running = 0
        self.overlap = False
        self.gate = threading.Event()
        self.gate.set()
        self.started = threading.Event()

    def __call__(self, edit: Edit) -> Outcome:
        self.running += 1
        self.overlap |= self.running > 1
        self.started.set()
        self.gate.wait(30)
        self.ran.append((edit.name, edit.args))
        self.running -= 1
        if edit.name == "bad":
            return Outcome(edit, "refused", len(self.ran), "no")
        return Outcome(edit, "applied", len(self.ran))


def test_edits_run_one_at_a_time_in_arrival_order():
    rec = Recorder()
    q = EditQueue(rec)
    go = threading.Barrier(4)
    put = []

    def work(k):
        go.wait()
        for j in range(25):
            put.append(q.put(Edit("move", {"k": k, "j": j})))

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert q.wait_idle(30)
    assert not rec.overlap
    by_seq = sorted(put, key=lambda e: e.seq)
    assert [e.seq for e in by_seq] == list(range(1, 101))
    assert rec.ran == [(e.name, e.args) for e in by_seq]  # arrival order
    for k in range(4):  # each thread's own order kept
        assert [a["j"] for n, a in rec.ran if a["k"] == k] == list(range(25))
    assert [o.edit.seq for o in q.log] == list(range(1, 101))
    q.stop()


def test_only_consecutive_moves_of_one_thing_coalesce():
    rec = Recorder()
    q = EditQueue(rec)
    rec.gate.clear()
    q.put(Edit("first", {}))
    assert rec.started.wait(30)  # the worker holds "first": the rest wait in the queue
    q.put(Edit("move", {"p": 1}, coalesce="h1"))
    q.put(Edit("move", {"p": 2}, coalesce="h1"))  # supersedes p=1
    q.put(Edit("move", {"p": 3}, coalesce="h2"))  # another handle: not coalesced
    q.put(Edit("move", {"p": 4}, coalesce="h1"))  # not consecutive with p=2: kept
    q.put(Edit("bad", {}))
    q.put(Edit("move", {"p": 5}, coalesce="h1"))  # after another edit: kept
    q.put(Edit("move", {"p": 6}))  # no key: never coalesced
    q.put(Edit("move", {"p": 7}))
    rec.gate.set()
    assert q.wait_idle(30)
    assert [a.get("p") for _, a in rec.ran] == [None, 2, 3, 4, None, 5, 6, 7]
    status = {o.edit.seq: o.status for o in q.log}
    assert sorted(status) == list(range(1, 10))  # every edit once
    assert status[2] == "superseded" and status[6] == "refused"
    assert list(status.values()).count("superseded") == 1
    q.stop()


def test_a_failing_apply_is_recorded_and_the_worker_goes_on():
    def apply(edit):
        if edit.name == "boom":
            raise RuntimeError("bug")
        return Outcome(edit, "applied", 1)

    q = EditQueue(apply)
    q.put(Edit("boom", {}))
    q.put(Edit("fine", {}))
    assert q.wait_idle(30)
    assert [(o.edit.name, o.status) for o in q.log] == [("boom", "refused"), ("fine", "applied")]
    assert "internal error: bug" in q.log[0].message
    q.stop()
