"""The benches: each runs from the repository root as `python -m bench.<name>`."""
