"""Build a Stack (and the solver settings) from YAML (config/wbc_stack.yaml).

    tasks:                        # name -> {type, ...constructor arguments}
      r_wrist: {type: cartesian, frame: r_wrist, gain: 1.0, orientation_gain: 1.0}
      com:     {type: com, gain: 1.0}
      com_xy:  {type: subtask, of: com, rows: [x, y]}
      postural: {type: postural, weighting: mass}
      min_effort: {type: min_effort, weights: effort_limits, gradient: analytic}
    stack:                        # levels, highest priority first
      - [r_wrist, com]                                   # names: weight = the task's weight (1.0)
      - [{r_wrist: 0.5}, com]                            # {name: weight}
      - {posture_beta: 1.0, tasks: [postural, min_effort]}   # weights beta, 1 - beta (the paper's mixing)
      - {tasks: [a, b], weights: [1.0, 0.1]}
    constraints:                  # hold at every level
      - {type: contact, frames: [l_sole]}
      - {type: joint_limits}
      - {type: velocity_limits, alpha: 0.5}
    solver: {backend: daqp, regularization: 1.0e-6, hierarchy_tolerance: 1.0e-6}
"""
from __future__ import annotations

from pathlib import Path

import yaml

from .constraints import Contact, JointLimits, LinearConstraint, VelocityLimits
from .solver import SolverSettings
from .stack import Level, Stack
from .tasks import Cartesian, CoM, MinimumEffort, Postural, SubTask

# libyaml's safe loader when PyYAML has it (the same documents, ~10x faster: a standby's configure reads the
# stack file), else the pure-Python one
SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

TASK_TYPES = {"cartesian": Cartesian, "com": CoM, "postural": Postural, "min_effort": MinimumEffort}
CONSTRAINT_TYPES = {"contact": Contact, "joint_limits": JointLimits, "velocity_limits": VelocityLimits,
                    "linear": LinearConstraint}


def default_config_path() -> Path:
    """config/wbc_stack.yaml of the source tree (development install), else the copy in share/coman_wbc."""
    source = Path(__file__).resolve().parents[3] / "config" / "wbc_stack.yaml"
    if source.is_file():
        return source
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("coman_wbc")) / "config" / "wbc_stack.yaml"


def _read(source) -> dict:
    if isinstance(source, dict):
        return source
    path = Path(source) if source is not None else default_config_path()
    with open(path) as f:
        return yaml.load(f, Loader=SAFE_LOADER)


def _make_tasks(spec: dict) -> dict:
    tasks, pending = {}, dict(spec)
    while pending:
        progressed = False
        for name, args in list(pending.items()):
            args = dict(args)
            kind = args.pop("type")
            if kind == "subtask":
                parent = args.pop("of")
                if parent not in tasks:
                    if parent not in spec:
                        raise KeyError(f"subtask {name!r} of unknown task {parent!r}")
                    continue
                tasks[name] = SubTask(tasks[parent], tuple(args.pop("rows")), name=name, **args)
            elif kind in TASK_TYPES:
                tasks[name] = TASK_TYPES[kind](name=name, **args)
            else:
                raise ValueError(f"task {name!r}: unknown type {kind!r} (types: {', '.join(TASK_TYPES)}, subtask)")
            del pending[name]
            progressed = True
        if not progressed:
            raise ValueError(f"circular subtask definitions: {', '.join(pending)}")
    return tasks


def _level(spec, tasks) -> Level:
    def get(name):
        if name not in tasks:
            raise KeyError(f"stack names unknown task {name!r}")
        return tasks[name]

    if isinstance(spec, dict):
        names = spec["tasks"]
        if "posture_beta" in spec:
            if len(names) != 2:
                raise ValueError("posture_beta mixes exactly two tasks: [postural, min_effort]")
            beta = float(spec["posture_beta"])
            if not 0.0 <= beta <= 1.0:
                raise ValueError("posture_beta is in [0, 1]")
            weights = [beta, 1.0 - beta]
        else:
            weights = spec.get("weights")
        items = [(get(n), None if weights is None else float(w))
                 for n, w in zip(names, weights or [None] * len(names))]
    else:
        items = []
        for item in spec:
            if isinstance(item, dict):
                (n, w), = item.items()
                items.append((get(n), float(w)))
            else:
                items.append((get(item), None))
    return Level([(t, t.weight if w is None else w) for t, w in items])


def load_stack(source=None) -> tuple[Stack, SolverSettings]:
    """(Stack, SolverSettings) from a YAML path, a dict, or None (config/wbc_stack.yaml)."""
    cfg = _read(source)
    tasks = _make_tasks(cfg.get("tasks", {}))
    levels = [_level(spec, tasks) for spec in cfg["stack"]]
    constraints = []
    for c in cfg.get("constraints", []):
        c = dict(c)
        kind = c.pop("type")
        if kind not in CONSTRAINT_TYPES:
            raise ValueError(f"unknown constraint type {kind!r} (types: {', '.join(CONSTRAINT_TYPES)})")
        c.setdefault("name", "contacts" if kind == "contact" else kind)
        constraints.append(CONSTRAINT_TYPES[kind](**c))
    settings = SolverSettings(**cfg.get("solver", {}))
    return Stack(levels, constraints), settings
