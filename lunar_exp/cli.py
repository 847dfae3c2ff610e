"""What the entry points do before Hydra starts a job: compose and validate the command
line's overrides, so that a malformed one is refused in one line (exit 2) before any run dir
is created or any simulation starts. Hydra's own errors (an unknown option, bad override
syntax) would otherwise exit 1 with a hint to set HYDRA_FULL_ERROR."""
from __future__ import annotations

import sys

# Hydra flags after which there is no single job to check (sweeps, help, completion, info).
_HYDRA_MODES = ("-m", "--multirun", "-sc", "--shell-completion", "-h", "--help", "--hydra-help",
                "-i", "--info", "-c", "--cfg", "-p", "--package", "--version", "-cp",
                "--config-path", "-cn", "--config-name", "-cd", "--config-dir", "--resolve",
                "--experimental-rerun")


def refuse(message: str, code: int = 2):
    print(f"config error: {message}", file=sys.stderr)
    sys.exit(code)


def precheck(config_name: str, argv=None, extra=None) -> None:
    """Exit 2 with one line unless the overrides in argv compose and validate. `extra`: a
    further check of the composed config (raising ConfigError)."""
    from lunar_exp.config import compose
    from lunar_exp.validate import ConfigError, validate

    argv = sys.argv[1:] if argv is None else argv
    if any(a.split("=")[0] in _HYDRA_MODES for a in argv):
        return
    overrides = [a for a in argv if not a.startswith("hydra.") and not a.startswith("hydra/")]
    try:
        cfg = compose(overrides, config_name=config_name)
    except Exception as e:  # noqa: BLE001 - every composition failure is the user's input
        text = str(e).strip().splitlines()
        refuse(text[0] if text else type(e).__name__)
    try:
        validate(cfg)
        if extra is not None:
            extra(cfg)
    except ConfigError as e:
        refuse(str(e))
