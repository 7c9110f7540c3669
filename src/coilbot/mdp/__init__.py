"""Markov decision problems: the CSR model, builders from the board, policies, tasks and files."""
