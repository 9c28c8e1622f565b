"""Closed-loop evaluation: episodes run by the streaming controller, results tables."""
