"""Closed loop in simulation: a car with imperfect actuators and sensors drives parkplan's plans."""
