"""Shared plumbing for the quarter-car SIL nodes: JointState wire codec, lock-step spinning,
episode messages, QoS and environment checks.
"""
