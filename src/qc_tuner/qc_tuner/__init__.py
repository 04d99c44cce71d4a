"""Particle-swarm tuning of the quarter-car controller gains, ITSE and ride metrics."""
