"""A module for tests/test_zygote.py's zygote to run: `main(argv)` as a node module's (argv[1] says what to do)."""
from __future__ import annotations

import os
import sys
import time


def main(argv) -> int:
    print(f"argv {' '.join(argv)}; session {os.getsid(0)}; parent {os.getppid()}; "
          f"COMAN_ZYGOTE_TEST {os.environ.get('COMAN_ZYGOTE_TEST')}", flush=True)
    if argv[1] == "exit":
        return int(argv[2])
    if argv[1] == "raise":
        raise RuntimeError("a bug at start-up")
    time.sleep(float(argv[2]))  # "sleep"
    print("slept", file=sys.stderr, flush=True)
    return 0
