"""Learning the free dynamics: the sparse Gaussian HMM and its initialisation."""
