"""Shared by the studies: where their results go, and the options every study takes."""
from __future__ import annotations

from pathlib import Path

from experiments.common import ROOT

RESULTS = ROOT / "studies" / "results"
RUNS = ROOT / "runs"


def add_output_options(p, runs: bool = False) -> None:
    """--out DIR (the results, default studies/results) and, for a study that caches its
    work, --runs DIR (default runs/): a smoke test points both at a temporary folder."""
    p.add_argument("--out", type=Path, default=RESULTS, help="results folder (default: %(default)s)")
    if runs:
        p.add_argument("--runs", type=Path, default=RUNS,
                       help="where finished work is cached (default: %(default)s)")
