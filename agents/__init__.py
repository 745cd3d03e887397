"""Agents for annav-gym: the paper's adaptive controller, its ablations and RL policies."""
