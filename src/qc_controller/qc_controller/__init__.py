"""LQR full-state feedback controller for the quarter-car SIL."""
