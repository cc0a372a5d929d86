"""Experiments: the paper's Table I, ablations and figures, built from run directories only."""
