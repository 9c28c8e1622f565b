"""The robot: the FR3's figures and observation rule, shared by sim, node, data and control."""
