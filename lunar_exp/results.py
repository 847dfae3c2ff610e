"""Results as data: what made each result, on which revision, and whether it still stands.

Every result writer (experiments/, studies/) records `provenance()`: a JSON result carries it
as its top-level "provenance" key, a Markdown one as its first block (an HTML comment, one
`key: value` a line, then one human line). The record:

    command      the command line that made it (`python -m studies.oracle --family gains`)
    revision     the git commit it ran on (short hash; "+dirty": tracked files other than
                 results and prose (NOT_CODE) had uncommitted changes; None outside a git
                 checkout)
    date         when it was written (ISO 8601, UTC)
    config_hash  sha256 of the resolved config as sorted JSON, first 12 hex digits (None: no
                 single config, or unknown)
    status       current (made on the current model and code path) | superseded by NAME (a
                 later result answers the same question) | history (an earlier model or setup)

`python -m lunar_exp.results` writes each results folder's INDEX.md (one row per result: its
.json, .md and .png together, with its question, command, revision, date, status and links);
`--check` exits 1 where an INDEX.md is out of date; `--mark STATUS PATH...` first gives results
a new status (`mark`: a result made on an earlier model becomes history); `--readme` rewrites
the README's headline table (between HEADLINE_BEGIN and HEADLINE_END) from the current headline
result and its ablation table (between ABLATION_BEGIN and ABLATION_END) from the current
ablation report.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import re
import shlex
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FOLDERS = ("experiments/results", "studies/results", "benchmarks/results")
ABLATION = "experiments/results/ablation/report.json"   # the ablation study (README's table)
# The README's headline: the ablation study's reference arm (the default run over its seeds)
# beside both baselines, from the study's report.
HEADLINE = ABLATION
HEADLINE_BEGIN, HEADLINE_END = "<!-- headline:begin -->", "<!-- headline:end -->"
ABLATION_BEGIN, ABLATION_END = "<!-- ablation:begin -->", "<!-- ablation:end -->"
FIELDS = ("command", "revision", "date", "config_hash", "status")
INDEX = "INDEX.md"
STATUS_ORDER = ("current", "superseded", "history")


# ---------------------------------------------------------------- the record

def command_line(argv=None) -> str:
    """argv (default sys.argv) as a shell line; a module run with `python -m` (argv[0] its
    file inside this checkout's packages) reads `python -m package.module ...`."""
    argv = [str(a) for a in (sys.argv if argv is None else argv)]
    if not argv:
        return ""
    head, first = [argv[0]], Path(argv[0])
    if first.suffix == ".py":
        try:
            rel = first.resolve().relative_to(ROOT)
        except ValueError:
            rel = None
        if rel is not None:
            parts = list(rel.with_suffix("").parts)
            if parts[-1] == "__main__":
                parts.pop()
            package = ROOT / parts[0]
            head = (["python", "-m", ".".join(parts)] if (package / "__init__.py").is_file()
                    else ["python", rel.as_posix()])
    return shlex.join([*head, *argv[1:]])


# What a result does not depend on: a change there leaves the revision clean (a study's
# state.json rewritten as it goes, a result written beside another, the prose).
NOT_CODE = (*FOLDERS, "docs", "README.md", "policies/README.md")


def revision(root: Path | str | None = None) -> str | None:
    """The short hash of root's git HEAD (default: this checkout), "+dirty" when tracked files
    other than NOT_CODE have uncommitted changes; None where root is not the top of a git
    checkout."""
    root = Path(root or ROOT).resolve()

    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True,
                              check=True, timeout=30).stdout.strip()

    try:
        if Path(git("rev-parse", "--show-toplevel")).resolve() != root:
            return None                        # a folder inside some other checkout
        head = git("rev-parse", "--short", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no", "--", ".",
                    *(f":(exclude){p}" for p in NOT_CODE))
    except (OSError, subprocess.SubprocessError):
        return None
    return head + ("+dirty" if dirty else "")


def code_changes(a: str, b: str, paths=("lunar_exp", "conf"),
                 root: Path | str | None = None) -> dict | None:
    """Files under `paths` that differ between revisions a and b, ignoring whitespace and
    blank lines: {path: [lines added, lines removed, kind]}, kind "comments" (the same YAML
    data or the same Python syntax tree, docstrings aside: only prose changed), "code", "new"
    or "deleted"; None where git cannot say (no checkout, an unknown or dirty revision)."""
    a, b = (r.removesuffix("+dirty") if r else r for r in (a, b))
    root = str(Path(root or ROOT))
    try:
        out = subprocess.run(["git", "-C", root, "diff", "--numstat", "-w",
                              "--ignore-blank-lines", a, b, "--", *paths],
                             capture_output=True, text=True, check=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError, TypeError):
        return None
    count = lambda n: 0 if n == "-" else int(n)     # noqa: E731 - git's "-": a binary file
    return {f: [count(x), count(y), _change_kind(root, a, b, f)]
            for x, y, f in (line.split("\t", 2) for line in out.splitlines())}


def _change_kind(root: str, a: str, b: str, path: str) -> str:
    """What a change to `path` between revisions a and b is (code_changes' kinds)."""
    def text(rev):
        done = subprocess.run(["git", "-C", root, "show", f"{rev}:{path}"],
                              capture_output=True, text=True, timeout=30)
        return done.stdout if done.returncode == 0 else None

    import yaml                 # omegaconf's dependency

    old, new = text(a), text(b)
    if old is None or new is None:
        return "new" if old is None else "deleted"
    try:
        if path.endswith((".yaml", ".yml")):
            same = yaml.safe_load(old) == yaml.safe_load(new)
        elif path.endswith(".py"):
            same = _syntax(old) == _syntax(new)
        else:
            same = False
    except (SyntaxError, ValueError, yaml.YAMLError):
        same = False
    return "comments" if same else "code"


def _syntax(source: str) -> str:
    """A Python module's syntax tree without its docstrings: equal for two sources whose
    code is the same and whose comments or docstrings differ."""
    import ast

    tree = ast.parse(source)
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (isinstance(body, list) and body and isinstance(body[0], ast.Expr)
                and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree)


def config_hash(config) -> str | None:
    """sha256 of the resolved config (an OmegaConf config or plain data) as JSON with sorted
    keys, first 12 hex digits; None for None."""
    if config is None:
        return None
    try:
        from omegaconf import OmegaConf

        if OmegaConf.is_config(config):
            config = OmegaConf.to_container(config, resolve=True)
    except ImportError:         # pragma: no cover - omegaconf is a dependency
        pass
    text = json.dumps(config, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def provenance(command=None, config=None, status: str = "current", *,
               root: Path | str | None = None) -> dict:
    """The record a result carries (module docstring). command: a shell line or an argv list
    (default sys.argv); config: the resolved config the result ran under (None: none)."""
    if command is None or not isinstance(command, str):
        command = command_line(command)
    check_status(status)
    return {"command": command, "revision": revision(root),
            "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "config_hash": config_hash(config), "status": status}


def check_status(status: str) -> str:
    if not (status in ("current", "history") or status.startswith("superseded by ")):
        raise ValueError(f"status {status!r}: current, history or 'superseded by NAME'")
    return status


# ---------------------------------------------------------------- in files

_BLOCK = re.compile(r"\A<!-- provenance\n(?P<body>.*?)\n-->\n(?:> Made by [^\n]*\n)?\n?", re.S)


def _value(v):
    return "null" if v is None else str(v).replace("\n", " ")


def markdown_block(prov: dict) -> str:
    """The Markdown block of a record: an HTML comment (key: value a line) and a human line."""
    keys = [*FIELDS, *(k for k in prov if k not in FIELDS)]
    lines = ["<!-- provenance", *(f"{k}: {_value(prov.get(k))}" for k in keys), "-->"]
    day = (prov.get("date") or "")[:10] or "an unknown date"
    lines.append(f"> Made by `{prov.get('command') or 'unknown'}` at revision "
                 f"{prov.get('revision') or 'unknown'}, {day}; status: {prov.get('status')}.")
    return "\n".join(lines) + "\n\n"


def split_markdown(text: str) -> tuple[dict | None, str]:
    """A Markdown result -> (its record or None, the text after the block)."""
    m = _BLOCK.match(text)
    if not m:
        return None, text
    prov = {}
    for line in m.group("body").splitlines():
        key, _, value = line.partition(": ")
        prov[key.strip()] = None if value == "null" else value
    return prov, text[m.end():]


def with_markdown_provenance(text: str, prov: dict) -> str:
    """text with its record replaced by (or, without one, preceded by) prov's block."""
    return markdown_block(prov) + split_markdown(text)[1]


def with_json_provenance(data: dict, prov: dict) -> dict:
    """data with prov as its first key, "provenance" (replacing an earlier one)."""
    if not isinstance(data, dict):
        raise TypeError(f"a JSON result is an object (a dict), not {type(data).__name__}")
    return {"provenance": prov, **{k: v for k, v in data.items() if k != "provenance"}}


def write_json(path: Path | str, data: dict, prov: dict, indent: int = 1) -> Path:
    from lunar_exp import jsonio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(jsonio.dumps(with_json_provenance(data, prov), indent=indent) + "\n")
    return path


def write_markdown(path: Path | str, text: str, prov: dict) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(with_markdown_provenance(text if text.endswith("\n") else text + "\n", prov))
    return path


def read_provenance(path: Path | str) -> dict | None:
    """The record of a .json or .md result (None: it has none, or it is neither)."""
    path = Path(path)
    if path.suffix == ".md":
        return split_markdown(path.read_text())[0]
    if path.suffix == ".json":
        try:
            data = json.loads(path.read_text())
        except ValueError:
            return None
        return data.get("provenance") if isinstance(data, dict) else None
    return None


def mark(paths, status: str) -> list[Path]:
    """Give results a new status, every other field of their records (and every byte of their
    data) as it was: how a result made on an earlier model becomes history. A folder stands
    for every .json and .md under it. -> the files changed. Refuses, before changing any,
    a file without a record."""
    check_status(status)
    files = []
    for p in map(Path, paths):
        files += sorted(f for f in p.rglob("*") if f.suffix in (".json", ".md")) \
            if p.is_dir() else [p]
    for f in files:
        if read_provenance(f) is None:
            raise ValueError(f"{f}: no provenance record to mark")
    changed = []
    for f in files:
        text = f.read_text()
        if f.suffix == ".md":
            prov = split_markdown(text)[0]
            new = with_markdown_provenance(text, {**prov, "status": status})
        else:
            # the record is the file's first key: its first "status" is the record's; replaced
            # in place so that a one-line record stays one line
            old = json.loads(text)
            new = re.sub(r'"status":\s*"[^"]*"', lambda _: f'"status": {json.dumps(status)}',
                         text, count=1)
            want = {**old, "provenance": {**old["provenance"], "status": status}}
            if json.loads(new) != want:
                raise ValueError(f"{f}: its record is not its first key; not marked")
        if new != text:
            f.write_text(new)
            changed.append(f)
    return changed


# ---------------------------------------------------------------- the index

_IMAGE = re.compile(r"!\[[^\]]*\]\(([^)\s]+\.png)\)")
_HEADING = re.compile(r"^#{1,6}\s+(.+?)\s*#*\s*$", re.M)


def _results(folder: Path) -> dict[str, list[Path]]:
    """name (path under folder without its suffix) -> its files; a PNG that a Markdown
    result shows (![...](x.png), same folder) belongs to that result."""
    files = sorted(p for p in folder.rglob("*") if p.is_file() and p.name != INDEX
                   and not any(part.startswith(".") for part in p.relative_to(folder).parts))
    name = lambda p: p.relative_to(folder).with_suffix("").as_posix()      # noqa: E731
    groups: dict[str, list[Path]] = {}
    owner: dict[Path, str] = {}
    for md in (p for p in files if p.suffix == ".md"):
        for target in _IMAGE.findall(md.read_text()):
            png = (md.parent / target).resolve()
            owner.setdefault(png, name(md))
    for part in (p for p in files if p.suffix == ".json"):
        whole = _part_of(part)
        if whole is not None and whole.is_file():
            owner.setdefault(part.resolve(), name(whole))
    for p in files:
        groups.setdefault(owner.get(p.resolve(), name(p)), []).append(p)
    order = {".json": 0, ".md": 1}
    return {k: sorted(v, key=lambda p: (order.get(p.suffix, 2), p.name))
            for k, v in sorted(groups.items())}


def _part_of(path: Path) -> Path | None:
    """The result a JSON file is part of (its "part_of": a path from its folder, e.g. a
    study's per-run records naming the report computed from them), or None."""
    if path.suffix != ".json":
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    whole = data.get("part_of") if isinstance(data, dict) else None
    return (path.parent / whole).resolve() if isinstance(whole, str) else None


def _question(files: list[Path]) -> str | None:
    """A result's question: its JSON's "question" field (top level or in its record), else
    its Markdown's first heading."""
    for p in files:
        if p.suffix == ".json":
            try:
                data = json.loads(p.read_text())
            except ValueError:
                continue
            if isinstance(data, dict):
                q = data.get("question") or (data.get("provenance") or {}).get("question")
                if q:
                    return str(q)
    for p in files:
        if p.suffix == ".md":
            m = _HEADING.search(split_markdown(p.read_text())[1])
            if m:
                return m.group(1)
    return None


def index_rows(folder: Path | str) -> list[dict]:
    """One row per result of folder: name, files, question and its record's fields (the
    JSON's record where there is one, else the Markdown's); current first, then superseded,
    then history, by name within each."""
    folder = Path(folder)
    rows = []
    for name, files in _results(folder).items():
        # a part whose whole is not (yet) written, a study's record before its report, stands
        # as a result of its own
        whole = [p for p in files if (w := _part_of(p)) is None or not w.is_file()]
        prov = None
        for p in whole:
            prov = prov or read_provenance(p)
        row = {"name": name, "files": [p.relative_to(folder).as_posix() for p in whole],
               "parts": [p.relative_to(folder).as_posix() for p in files if p not in whole],
               "question": _question(whole), "provenance": prov is not None}
        row.update({k: (prov or {}).get(k) for k in FIELDS})
        rows.append(row)
    rank = lambda r: next((i for i, s in enumerate(STATUS_ORDER)              # noqa: E731
                           if (r["status"] or "").startswith(s)), len(STATUS_ORDER))
    return sorted(rows, key=lambda r: (rank(r), r["name"]))


def _cell(text) -> str:
    return "-" if text in (None, "") else str(text).replace("|", "\\|").replace("\n", " ")


def _code(text) -> str:
    return "-" if not text else "`" + str(text).replace("|", "\\|").replace("`", "'") + "`"


def render_index(folder: Path | str, title: str | None = None) -> str:
    """folder's INDEX.md."""
    folder = Path(folder)
    rows = index_rows(folder)
    names = {r["name"]: r for r in rows}
    if title is None:
        try:
            title = folder.resolve().relative_to(ROOT).as_posix()
        except ValueError:
            title = folder.name
    out = [f"# {title}", "",
           "Generated by `python -m lunar_exp.results` from each result's provenance (its JSON's "
           "\"provenance\" key, its Markdown's first block); do not edit by hand "
           "(`python -m lunar_exp.results --check` says whether it is up to date). Status: "
           "*current*, made on the current model and code path; *superseded by X*, X answers "
           "the same question later; *history*, made on an earlier model or setup (kept as "
           "the record, not as today's numbers).", "",
           "| result | question | command | revision | date | status | files |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        status = r["status"] or "unknown (no provenance)"
        if status.startswith("superseded by "):
            target = status.removeprefix("superseded by ").strip()
            if target in names:
                status = f"superseded by [{target}]({names[target]['files'][0]})"
        suffixes = [Path(f).suffix for f in r["files"]]
        links = " ".join(f"[{Path(f).suffix.lstrip('.') if suffixes.count(Path(f).suffix) == 1 else Path(f).name}]({f})"
                         for f in r["files"])
        for d in sorted({Path(f).parent.as_posix() for f in r["parts"]}):
            n = sum(Path(f).parent.as_posix() == d for f in r["parts"])
            links += f" [{Path(d).name}/ ({n} parts)]({d})"
        out.append(f"| {_cell(r['name'])} | {_cell(r['question'])} | {_code(r['command'])} | "
                   f"{_cell(r['revision'])} | {_cell((r['date'] or '')[:10])} | {status} | "
                   f"{links} |")
    return "\n".join(out) + "\n"


def stale_indexes(folders) -> list[Path]:
    """The INDEX.md of each folder that is missing or differs from render_index."""
    return [Path(f) / INDEX for f in folders
            if not (Path(f) / INDEX).is_file()
            or (Path(f) / INDEX).read_text() != render_index(f)]


def write_indexes(folders) -> list[Path]:
    written = []
    for f in folders:
        f = Path(f)
        if f.is_dir():
            (f / INDEX).write_text(render_index(f))
            written.append(f / INDEX)
    return written


# ---------------------------------------------------------------- the headline table

def _fmt(values, spec: str = "{:.2f}") -> str:
    import numpy as np

    values = [float(v) for v in values]
    if len(values) == 1:
        return spec.format(values[0])
    return f"{spec.format(np.mean(values))} ± {spec.format(np.std(values, ddof=1))}"


HEADLINE_COLUMNS = ("success", "median_peak_lin", "lin_within", "median_peak_ang", "ang_within")


# Headline results written before the default run's variant was named "default" call it
# "paper"; "paper" names the paper's own numbers only.
LEGACY_VARIANT_NAMES = {"paper": "default"}


_HEADLINE_HEAD = ["| scenario | policy | success | median peak lin (m/s^2) | peak lin <= 2.0 | "
                  "median peak ang (rad/s^2) | peak ang <= 12 |", "|---" * 7 + "|"]


def _headline_rows(scenario: str, episodes: int, rows: dict) -> list[str]:
    """One headline line per policy: name -> column -> its values (one, or one per seed)."""
    return [f"| {scenario} ({episodes}) | {name} | "
            + " | ".join(_fmt(r[c]) for c in HEADLINE_COLUMNS) + " |" for name, r in rows.items()]


def render_study_headline(report: dict) -> str:
    """The headline table of an ablation report (experiments/ablation.py's JSON): per scenario
    the baselines, then the reference arm, the default run (mean ± std over its seeds)."""
    lines = list(_HEADLINE_HEAD)
    ref = report["reference"]
    for scenario, episodes in report["study"]["episodes"].items():
        rows = {b: {c: [per[scenario][c]] for c in HEADLINE_COLUMNS}
                for b, per in report["baselines"].items()}
        mine = report["arms"][ref][scenario]
        seeds = len(mine[HEADLINE_COLUMNS[0]]["per_seed"])
        rows[f"default ({seeds} seeds)"] = {c: list(mine[c]["per_seed"].values())
                                            for c in HEADLINE_COLUMNS}
        lines += _headline_rows(scenario, episodes, rows)
    return "\n".join(lines + _against_controller(report)) + "\n"


def _against_controller(report: dict) -> list[str]:
    """The default against the controller: the pooled paired interval per scenario (the
    report's impedance − reference row, turned round) and the seed-by-seed criterion."""
    ctrl = (report.get("paired_baselines") or {}).get("impedance")
    ac = report.get("against_controller") or {}
    if not ctrl or not ac.get("per_seed"):
        return []
    softness = {"worse": "softer", "better": "harder", "not separable": "not separable"}
    cells = []
    for sc, per in ctrl.items():
        d = per["median_peak_lin"]
        cells.append(f"{sc} {-d['diff']:+.2f} [{-d['high']:+.2f}, {-d['low']:+.2f}] "
                     f"{softness[d['verdict']]}")
    seeds = [c["met"] for per in ac["per_seed"].values() for c in per.values()]
    return ["", "Default − controller in the median peak lin (m/s^2; 95 % paired interval over "
                "the episodes and seeds): " + "; ".join(cells) + f". Seed by seed, {sum(seeds)} "
                f"of {len(seeds)} cells land at least 95 % and below the controller's median "
                f"(the aim is every cell: {'met' if ac.get('met') else 'not met'})."]


def render_headline(result: dict) -> str:
    """The headline table of a headline result (experiments/headline.py's JSON): per scenario
    the baselines, then each learned variant (mean ± std over its seeds)."""
    lines = list(_HEADLINE_HEAD)
    for scenario, episodes in result["scenarios"].items():
        rows = {b: {c: [v[c]] for c in HEADLINE_COLUMNS}
                for b, v in result["baselines"][scenario].items()}
        for variant, per in result["learned"].items():
            if per.get(scenario):
                name = LEGACY_VARIANT_NAMES.get(variant, variant)
                rows[f"{name} ({len(per[scenario])} seeds)"] = {
                    c: [v[c] for v in per[scenario].values()] for c in HEADLINE_COLUMNS}
        lines += _headline_rows(scenario, episodes, rows)
    return "\n".join(lines) + "\n"


def _current(path: Path | str) -> tuple[dict | None, str]:
    """A current result JSON, or None and the README line that says why none is shown (no
    stale numbers)."""
    path = Path(path)
    shown = path.relative_to(ROOT).as_posix() if path.is_relative_to(ROOT) else str(path)
    if not path.is_file():
        return None, (f"No current result: `python -m experiments.ablation` writes `{shown}`, "
                      "then `python -m lunar_exp.results --readme` this table.\n")
    result = json.loads(path.read_text())
    prov = result.get("provenance") or {}
    if prov.get("status") != "current":
        return None, (f"`{shown}` is {prov.get('status') or 'without provenance'} (revision "
                      f"{prov.get('revision')}): not shown; `python -m experiments.ablation` "
                      "writes a current one.\n")
    return result, ""


def headline_table(path: Path | str = ROOT / HEADLINE) -> str:
    """The README's headline table (between its markers) from a current ablation report (its
    reference arm) or headline result JSON; a line saying there is none otherwise."""
    result, why = _current(path)
    if result is None:
        return why
    return render_study_headline(result) if "reference" in result else render_headline(result)


def render_ablation(report: dict) -> str:
    """The README's ablation table of an ablation report (experiments/ablation.py's JSON): per
    arm, success on the envelope, the median episode-peak linear acceleration on each scenario
    and the angular one on the envelope, mean ± std over seeds, each arm's verdict against the
    reference arm (the baselines are the headline's)."""
    scenarios = list(report["study"]["episodes"])
    ref = report["reference"]
    first = scenarios[0]
    lines = [f"| policy | seeds | success ({first}) | "
             + " | ".join(f"median peak lin, {sc} (m/s^2)" for sc in scenarios)
             + f" | median peak ang, {first} (rad/s^2) |",
             "|---" * (len(scenarios) + 4) + "|"]
    def cell(arm, sc, key):
        d = report["arms"][arm][sc][key]
        text = _fmt(list(d["per_seed"].values()))
        verdict = report["paired"].get(arm, {}).get(sc, {}).get(key, {}).get("verdict")
        return f"{text} ({verdict})" if verdict else text
    for arm, per in report["arms"].items():
        name = f"{arm} (reference)" if arm == ref else arm
        lines.append(f"| {name} | {per[first]['success']['n']} | {cell(arm, first, 'success')} | "
                     + " | ".join(cell(arm, sc, "median_peak_lin") for sc in scenarios)
                     + f" | {cell(arm, first, 'median_peak_ang')} |")
    missing = report.get("missing") or []
    if missing:
        which = ", ".join(missing) if len(missing) <= 3 else "the report lists them"
        lines += ["", f"Incomplete: {len(missing)} of {len(report.get('runs') or missing)} runs "
                      f"not finished ({which})."]
    return "\n".join(lines) + "\n"


def ablation_table(path: Path | str = ROOT / ABLATION) -> str:
    """The README's ablation block: the table of the current ablation report, or a line saying
    that there is none."""
    report, why = _current(path)
    return why if report is None else render_ablation(report)


def readme_block(text: str, begin: str = HEADLINE_BEGIN, end: str = HEADLINE_END) -> str | None:
    """The text between the README's markers (None: no markers)."""
    i, j = text.find(begin), text.find(end)
    if i < 0 or j < i:
        return None
    return text[i + len(begin):j].strip("\n") + "\n"


def with_readme_block(text: str, table: str, begin: str = HEADLINE_BEGIN,
                      end: str = HEADLINE_END) -> str:
    i, j = text.find(begin), text.find(end)
    if i < 0 or j < i:
        raise ValueError(f"no {begin} ... {end} markers")
    return text[:i + len(begin)] + "\n" + table + text[j:]


def readme_blocks(headline: Path | str = ROOT / HEADLINE,
                  ablation: Path | str = ROOT / ABLATION) -> dict:
    """(begin, end) markers -> the README block generated between them."""
    return {(HEADLINE_BEGIN, HEADLINE_END): headline_table(headline),
            (ABLATION_BEGIN, ABLATION_END): ablation_table(ablation)}


# ---------------------------------------------------------------- entry point

def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m lunar_exp.results",
                                description="Write (or --check) each results folder's INDEX.md.")
    p.add_argument("--check", action="store_true",
                   help="write nothing; exit 1 if an INDEX.md (or the README's headline table "
                        "with --readme) is out of date")
    p.add_argument("--readme", action="store_true",
                   help="also the README's headline and ablation tables, from --headline and "
                        "--ablation")
    p.add_argument("--headline", default=str(ROOT / HEADLINE))
    p.add_argument("--ablation", default=str(ROOT / ABLATION))
    p.add_argument("--folders", nargs="+", help=f"default: {' '.join(FOLDERS)} (of this checkout)")
    p.add_argument("--mark", nargs="+", metavar=("STATUS", "PATH"),
                   help="first give these results (files, or folders: every .json and .md "
                        "in them) this status: history, current or 'superseded by NAME'")
    args = p.parse_args(argv)
    if args.mark:
        if len(args.mark) < 2:
            p.error("--mark STATUS PATH [PATH ...]")
        try:
            for f in mark(args.mark[1:], args.mark[0]):
                print(f"{f}: {args.mark[0]}")
        except (ValueError, OSError) as e:
            p.error(str(e))
    folders = [Path(f) for f in (args.folders or [ROOT / f for f in FOLDERS])]
    folders = [f for f in folders if f.is_dir()]
    for f in folders:
        for r in index_rows(f):
            if not r["provenance"]:
                print(f"warning: {f / r['name']}: no provenance", file=sys.stderr)
    readme = ROOT / "README.md"
    blocks = readme_blocks(args.headline, args.ablation) if args.readme else {}
    if args.check:
        stale = stale_indexes(folders)
        if readme.is_file() and any(
                readme_block(readme.read_text(), *m) not in (None, table)
                for m, table in blocks.items()):
            stale.append(readme)
        for s in stale:
            print(f"{s}: out of date; run python -m lunar_exp.results"
                  + (" --readme" if s == readme else ""), file=sys.stderr)
        return 1 if stale else 0
    for w in write_indexes(folders):
        print(w)
    if args.readme:
        text = readme.read_text()
        for (begin, end), table in blocks.items():
            if readme_block(text, begin, end) is None:
                print(f"{readme}: no {begin} ... {end} markers; not changed", file=sys.stderr)
                return 1
            text = with_readme_block(text, table, begin, end)
        readme.write_text(text)
        print(readme)
    return 0


if __name__ == "__main__":
    sys.exit(main())
