"""The paper's experiments, reproducible from a seed: grid world and car."""
