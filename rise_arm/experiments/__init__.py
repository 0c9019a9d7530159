"""Experiments built on the core: the paper's section V reproduction."""
