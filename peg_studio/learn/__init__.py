"""Scoring and learning: STL robustness, performance graphs, rewards and policies; never pygame."""
