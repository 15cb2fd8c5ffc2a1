"""Whole-body stack-of-tasks IK: cascade of QPs with hard and soft priorities (ROS-free library + wbc_node)."""
