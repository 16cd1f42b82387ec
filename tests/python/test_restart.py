"""job.wait() goes on through a server restart: the stream ends when the server stops, the
client reconnects to the new process on the same port and store with Last-Event-ID, and the
wait returns the job as the second attempt finished it."""

from __future__ import annotations

import threading

from conftest import RUN_TIMEOUT_S, smoke_case, start_lab


def test_wait_survives_a_server_restart(tmp_path):
    # Checkpoints every half second: the requeued job resumes instead of starting over.
    server = start_lab(tmp_path, ["--checkpoint-interval", "0.5"])
    try:
        client = server.client("alice")
        # Ten times the smoke case's pull, so that it is still running when the server stops.
        case = smoke_case(**{"/name": "restarted", "/stages/0/end/value": 0.006})
        case["outputs"]["snapshot_every"] = 100_000
        job = client.submit(case)

        events = []
        checkpointed = threading.Event()
        outcome = {}

        def on_event(kind, data):
            events.append((kind, data))

        def follow():
            try:
                outcome["job"] = client.job(job.id).wait(
                    progress=False, timeout=RUN_TIMEOUT_S, on_event=on_event
                )
            except BaseException as e:  # reported by the main thread
                outcome["error"] = e

        waiter = threading.Thread(target=follow)
        waiter.start()
        # The event to restart on: the job has a checkpoint and the waiter's stream has
        # delivered progress (so the wait is following the stream, not yet connecting).
        watcher = server.client("alice")

        def watch(kind, data):
            if kind == "progress" and any(k == "progress" for k, _ in events):
                if watcher.job(job.id).data.get("checkpoint_step") is not None:
                    checkpointed.set()
                    raise _Seen()

        try:
            watcher.job(job.id).wait(progress=False, timeout=RUN_TIMEOUT_S, on_event=watch)
        except _Seen:
            pass
        assert checkpointed.is_set(), "the job finished before it could be interrupted"

        server.stop()
        server.start()  # same port, same store
        waiter.join(RUN_TIMEOUT_S)
        assert not waiter.is_alive(), "wait() did not return after the restart"
        assert "error" not in outcome, outcome.get("error")
        ended = outcome["job"]
        assert ended.state == "succeeded", ended.data
        assert ended["attempt"] == 2  # the restart interrupted the first attempt
        assert ended["resumed_from_step"] is not None
        # The old server ended the stream; the new one's stream took up after it: the second
        # attempt's start and the end, with progress in between.
        kinds = [k for k, _ in events]
        shutdown = next(
            i for i, (k, d) in enumerate(events) if k == "end" and d["reason"] == "server shutting down"
        )
        after = [d["state"] for k, d in events[shutdown:] if k == "state"]
        assert "running" in after and after[-1] == "succeeded", after
        assert "progress" in kinds[shutdown:]
        # What wait() returned is what the restarted server has.
        assert client.job(job.id).data["summary"] == ended["summary"]
    finally:
        server.stop()


class _Seen(Exception):
    pass
