"""Experiments on top of the envs and agents: episode runner, evaluation, Ray backend, benchmarks, plots."""
