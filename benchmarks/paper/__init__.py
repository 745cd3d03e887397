"""Reproduction of the paper's section 5: episodes, numbers, figures."""
