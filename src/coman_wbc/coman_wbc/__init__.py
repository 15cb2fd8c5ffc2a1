"""Whole-body stack-of-tasks IK: cascade of QPs with hard and soft priorities (ROS-free library + wbc_node).

The library (no ROS here): `RobotModel` (pinocchio + the tick state), tasks (`Cartesian`, `CoM`, `Postural`,
`MinimumEffort`, row selection `task[rows]`), constraints (`JointLimits`, `VelocityLimits`, `Contact`,
`LinearConstraint`), the `Stack` (`(a + b) / (c + d) << limits`), the `HierarchicalSolver` (one QP per level,
back-ends daqp / proxsuite / qpsolvers) and the `WholeBodyIK` front-end. See docs/wbc.md.
"""
from .config import load_stack
from .constraints import Contact, JointLimits, LinearConstraint, VelocityLimits
from .ik import WholeBodyIK
from .integrator import integrate
from .model import RobotModel, RobotState
from .solver import CycleStatus, HierarchicalSolver, LevelStatus, SolverSettings
from .stack import Level, Stack
from .tasks import Cartesian, CoM, MinimumEffort, Postural, SubTask, Task

__all__ = ["RobotModel", "RobotState", "Task", "SubTask", "Cartesian", "CoM", "Postural", "MinimumEffort",
           "JointLimits", "VelocityLimits", "Contact", "LinearConstraint", "Level", "Stack",
           "HierarchicalSolver", "SolverSettings", "LevelStatus", "CycleStatus", "WholeBodyIK", "integrate",
           "load_stack"]
