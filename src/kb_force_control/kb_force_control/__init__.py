"""What runs beside a real robot: Kalman force filter, force reference and the adaptive Kelvin-Boltzmann force controller."""
