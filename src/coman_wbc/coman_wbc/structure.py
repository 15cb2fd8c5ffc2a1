"""One counter of structural changes: a task (de)activated, a constraint whose row count changed.

The solver re-sizes its QPs only when the structure of the stack changed; comparing the whole structure every
tick cost more than a level's QP assembly, so every change bumps this counter and the solver compares the
structure only when the counter moved (shared by all stacks: a change in one makes the others look once).
"""
from __future__ import annotations

import itertools

_counter = itertools.count(1)
revision = 0


def changed() -> None:
    global revision
    revision = next(_counter)
