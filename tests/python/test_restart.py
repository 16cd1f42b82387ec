"""job.wait() goes on through a server restart: the stream ends when the server stops, the
client reconnects to the new process on the same port and store with Last-Event-ID, and the
wait returns once the job, resumed from its checkpoint by the new server, has ended."""

from __future__ import annotations

import threading

from conftest import RUN_TIMEOUT_S, endless_case, start_lab


def test_wait_survives_a_server_restart(tmp_path):
    # Checkpoints every half second: the requeued job resumes instead of starting over.
    server = start_lab(tmp_path, ["--checkpoint-interval", "0.5"])
    try:
        client = server.client("alice")
        job = client.submit(endless_case("restarted"))

        events = []
        shutdown_seen = threading.Event()
        progress_after_restart = threading.Event()
        outcome = {}

        def on_event(kind, data):
            events.append((kind, data))
            if kind == "end" and data["reason"] == "server shutting down":
                shutdown_seen.set()
            if kind == "progress" and shutdown_seen.is_set():
                progress_after_restart.set()

        def follow():
            try:
                outcome["job"] = client.job(job.id).wait(
                    progress=False, timeout=RUN_TIMEOUT_S, on_event=on_event
                )
            except BaseException as e:  # reported by the main thread
                outcome["error"] = e

        waiter = threading.Thread(target=follow)
        waiter.start()

        # The moment to restart: the job has a checkpoint and the waiter's stream delivers
        # progress (the wait is following the stream, not still connecting).
        def checkpointed(kind, data):
            if kind == "progress" and any(k == "progress" for k, _ in events):
                if client.job(job.id).data.get("checkpoint_step") is not None:
                    raise _Seen()

        try:
            client.job(job.id).wait(progress=False, timeout=RUN_TIMEOUT_S, on_event=checkpointed)
        except _Seen:
            pass
        assert client.job(job.id).state == "running"

        server.stop()
        assert shutdown_seen.wait(RUN_TIMEOUT_S), "the old server did not end the stream"
        assert waiter.is_alive()  # wait() did not give up with the server gone
        server.start()  # same port, same store
        # The waiter reconnects by itself and hears the resumed run.
        assert progress_after_restart.wait(RUN_TIMEOUT_S), events[-5:]
        resumed = client.job(job.id)
        assert resumed["attempt"] == 2 and resumed["resumed_from_step"] is not None

        resumed.cancel()
        waiter.join(RUN_TIMEOUT_S)
        assert not waiter.is_alive(), "wait() did not return"
        assert "error" not in outcome, outcome.get("error")
        ended = outcome["job"]
        assert ended.state == "cancelled" and ended["attempt"] == 2, ended.data
        # After the old server's end, the new server's stream: the requeued job running again,
        # then cancelled; the final state arrived on the stream, not only by a re-read.
        shutdown = next(i for i, (k, d) in enumerate(events) if k == "end")
        after = [d["state"] for k, d in events[shutdown:] if k == "state"]
        assert "running" in after and after[-1] == "cancelled", after
    finally:
        server.stop()


class _Seen(Exception):
    pass
