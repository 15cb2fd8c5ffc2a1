"""Decentralized joint impedance, one process per limb: tau = Kq (q_d - q) - Kd qdot + g(q)."""
