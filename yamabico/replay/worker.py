"""The second process of a replay: ``python -m yamabico.replay.worker JOB LOG WINDOW_MS``.

Runs one job of :func:`yamabico.replay.audit.run_job` and writes its result,
pickled, to standard output (a temporary file of the parent). Exit status 2
when the log cannot be read: the parent, which reads it too, says why.
"""

from __future__ import annotations

import pickle
import sys

from yamabico.errors import YamabicoError
from yamabico.replay.audit import run_job


def main(argv: list[str]) -> int:
    """Run the job named in ``argv`` (job, log path, window [ms])."""
    job, path, window_ms = argv[0], argv[1], int(argv[2])
    try:
        result = run_job(job, path, window_ms)
    except YamabicoError:
        return 2
    pickle.dump(result, sys.stdout.buffer, protocol=pickle.HIGHEST_PROTOCOL)
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
