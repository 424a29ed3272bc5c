"""Simulated world: the D2M2 dynamics plant and the Kelvin-Boltzmann beating-heart tissue."""
