"""One-off studies behind the project's choices and bounds, run as modules from the
repository root (`python -m studies.oracle`). Results: studies/results/ (INDEX.md lists
them)."""
