"""``server.analysis``: comparisons over seeds and the paper's plots."""
