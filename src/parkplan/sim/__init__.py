"""The closed loop (issue 21): what the car senses, the map it builds, the slots it finds."""
