"""Policies on the simulated (or recorded) FR3: datasets, encoders, methods, training, eval."""
