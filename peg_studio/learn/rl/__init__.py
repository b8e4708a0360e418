"""Reinforcement learners, IRL baselines and policy evaluation."""
