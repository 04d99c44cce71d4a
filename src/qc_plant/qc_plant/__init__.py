"""Quarter-car plant: vehicle presets, state-space model, exact discretisation and the lock-step
plant node (simulation time master).
"""
