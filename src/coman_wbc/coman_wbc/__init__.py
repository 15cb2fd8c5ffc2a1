"""Whole-body stack-of-tasks IK with hard and soft priorities (ROS-free library + wbc_node).

The library (no ROS here): `RobotModel` (pinocchio + the tick state), tasks (`Cartesian`, `CoM`, `Postural`,
`MinimumEffort`, row selection `task[rows]`), constraints (`JointLimits`, `VelocityLimits`, `Contact`,
`LinearConstraint`), the `Stack` (`(a + b) / (c + d) << limits`), the `HierarchicalSolver` and the
`WholeBodyIK` front-end. The solver's default (`hierarchy="daqp"`) solves the whole stack in one call of DAQP's
hierarchical solver; the cascade (one QP per level, back-ends daqp / proxsuite / qpsolvers) solves the cycles
that call cannot: a stack of one level, levels with different bounds (velocity allocation, alpha_1 < 1: the
paper's Table I, config/wbc_stack.yaml, runs on it), the chatter damping on, or an answer failing its check;
`hierarchy="cascade"` always. See docs/wbc.md, "Two hierarchies".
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
