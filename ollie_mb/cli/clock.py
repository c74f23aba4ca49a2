"""When the command started: imported first by :mod:`ollie_mb.cli`, before the heavy imports, so that a
summary's total counts the whole process (seconds of ``time.perf_counter``)."""

import time

STARTED = time.perf_counter()
