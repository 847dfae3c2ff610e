"""The paper's experiments, run as modules from the repository root
(`python -m experiments.drop_test`): what a user reruns. Results: experiments/results/
(INDEX.md lists them)."""
