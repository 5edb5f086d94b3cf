"""Benchmarks: speed of each phase, the verifier's worth, and the paper's mission experiment."""
