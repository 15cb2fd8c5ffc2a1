"""Tasks: each fills A (m x nv) and b (m) in place from the tick's RobotState."""
from .base import SubTask, Task
from .cartesian import Cartesian, as_se3
from .com import CoM
from .min_effort import MinimumEffort
from .postural import Postural

__all__ = ["Task", "SubTask", "Cartesian", "CoM", "Postural", "MinimumEffort", "as_se3"]
