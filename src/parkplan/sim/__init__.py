"""Closed loop in simulation: a car with imperfect actuators and sensors drives parkplan's plans,
replans on the way, and in a lot it has not seen finds a free slot and parks."""
