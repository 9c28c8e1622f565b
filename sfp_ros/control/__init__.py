"""The streaming controller: the one per-tick loop policy_node and the evaluation both run."""
