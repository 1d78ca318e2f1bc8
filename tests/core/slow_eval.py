"""``python -m tests.core.slow_eval ARGS``: the real ``nighttrack`` CLI, with frames slowed down.

The ``identity`` tracker is patched to sleep :data:`DELAY` seconds per frame of every sequence whose name
starts with ``slow``, so that a test can signal an ``eval --workers 2`` while its workers are busy (and
after the quick sequences are written). Nothing else differs from ``python -m nighttrack``.
"""

from __future__ import annotations

import sys
import time

#: Seconds per frame of a ``slow*`` sequence.
DELAY = 0.05


def _patch() -> None:
    from nighttrack import loop

    real = loop.run_sequence

    def slow(tracker, sequence, *args, **kwargs):
        if sequence.name.startswith("slow"):
            track = tracker.track

            def slow_track(frame):
                time.sleep(DELAY)
                return track(frame)

            tracker.track = slow_track
        return real(tracker, sequence, *args, **kwargs)

    loop.run_sequence = slow


if __name__ == "__main__":
    _patch()
    from nighttrack.cli import main

    sys.exit(main(sys.argv[1:]))
