"""Constraints: box bounds (joint limits eq. 7-8, velocity limits with allocation eq. 9-12), stance contacts,
generic linear rows. All hold at every level."""
from .base import BoundConstraint, Constraint, EqualityConstraint, InequalityConstraint
from .contact import Contact, LinearConstraint
from .limits import JointLimits, VelocityLimits

__all__ = ["Constraint", "BoundConstraint", "EqualityConstraint", "InequalityConstraint", "JointLimits",
           "VelocityLimits", "Contact", "LinearConstraint"]
