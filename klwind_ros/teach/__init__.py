"""Synthetic data: the teacher stand-in that makes demonstrations."""
