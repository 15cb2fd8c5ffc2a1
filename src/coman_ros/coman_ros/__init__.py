"""Small adapters every COMAN node shares: running a node, declaring ranged parameters, JointState <-> numpy.

Nodes stay thin: they convert messages with these helpers and call the ROS-free libraries.
"""
