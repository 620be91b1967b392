"""Child processes that end with the process that started them."""

from __future__ import annotations

import os
import signal
import threading
import time


def stop_with_parent(parent: int) -> None:
    """End this process (as by ``SIGTERM``) once its parent ``parent`` is gone.

    A ``kill -9`` of the parent runs none of its clean-up, and its children, re-parented, would go on
    working (training, writing results); a daemon thread checks the parent once a second. Used by the
    experiment runner's pool workers and by the actor processes of asynchronous training.

    :param parent: the pid to outlive no longer than a second (``os.getppid()`` at the child's start).
    """

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=watch, name="stop-with-parent", daemon=True).start()
