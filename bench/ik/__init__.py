"""Helpers of bench/ik_opensot_protocol.py (OpenSoT's IK protocol on COMAN): the goals and the error
evaluator (protocol), our stacks (ours), pink and mink (peers), the constrained best error (best)."""
