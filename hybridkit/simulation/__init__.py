"""Continuous dynamics and the event-driven simulation of a hybrid system."""
