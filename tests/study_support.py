"""Shared helpers of the study tests: a small stimuli folder and a live uvicorn server on 127.0.0.1:0."""

from __future__ import annotations

import contextlib
import socket
import threading
import time

ADMIN = "admin-token-for-tests"
SYSTEMS = ("gt_nn", "ik")


def export_small_stimuli(folder, num_targets: int = 16):
    from pointing_task.study.stimuli import export_stimuli

    return export_stimuli(list(SYSTEMS), folder, num_targets=num_targets, seed=3)


@contextlib.contextmanager
def live_server(app):
    """Run ``app`` with uvicorn in a thread on a free loopback port; yield its base URL."""
    import uvicorn

    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not server.started:
        if time.monotonic() > deadline:
            raise RuntimeError("uvicorn did not start in 20 s")
        time.sleep(0.02)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(10)
        sock.close()
