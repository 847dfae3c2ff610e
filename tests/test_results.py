"""Results as data (lunar_exp/results.py): the provenance every result records, the results
folders' INDEX.md, and the README's headline table generated from the headline result."""
import json
import re
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from lunar_exp import results as R

ROOT = Path(__file__).resolve().parent.parent


def _git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(repo), "-c", "user.email=t@example.org",
                           "-c", "user.name=t", *args], capture_output=True, text=True,
                          check=True).stdout.strip()


# ------------------------------------------------------------------ provenance()

def test_provenance_records_command_revision_date_config_and_status():
    p = R.provenance(["/anywhere/run.py", "--episodes", "2", "x=${a}"], {"b": 1, "a": [1, 2]})
    assert list(p) == ["command", "revision", "date", "config_hash", "status"]
    assert p["command"] == "/anywhere/run.py --episodes 2 'x=${a}'"      # a shell line
    assert p["status"] == "current"
    when = datetime.fromisoformat(p["date"])
    assert when.utcoffset().total_seconds() == 0
    assert abs((datetime.now(timezone.utc) - when).total_seconds()) < 60
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                          capture_output=True, text=True, check=True).stdout.strip()
    assert p["revision"].removesuffix("+dirty") == head
    assert R.provenance("python -m x", status="history")["command"] == "python -m x"
    assert R.provenance(status="superseded by sb3_lr3e-4")["status"] == "superseded by sb3_lr3e-4"
    with pytest.raises(ValueError, match="status"):
        R.provenance(status="old")


def test_the_default_command_is_this_process_s_argv(monkeypatch):
    monkeypatch.setattr(sys, "argv", [str(ROOT / "studies" / "oracle.py"), "--family", "gains"])
    assert R.provenance()["command"] == "python -m studies.oracle --family gains"
    monkeypatch.setattr(sys, "argv", [str(ROOT / "lunar_exp" / "results.py"), "--check"])
    assert R.provenance()["command"] == "python -m lunar_exp.results --check"


def test_the_config_hash_is_of_the_resolved_config_as_sorted_json():
    a = R.config_hash({"x": 1, "y": {"z": [1, 2]}})
    assert a == R.config_hash({"y": {"z": [1, 2]}, "x": 1}) and len(a) == 12
    assert a != R.config_hash({"x": 2, "y": {"z": [1, 2]}})
    cfg = OmegaConf.create({"x": 1, "y": {"z": [1, "${x}"]}})
    assert R.config_hash(cfg) == R.config_hash({"x": 1, "y": {"z": [1, 1]}})   # resolved
    assert R.config_hash(None) is None and R.provenance("c")["config_hash"] is None


def test_the_revision_is_dirty_with_uncommitted_tracked_changes_and_none_outside_git(tmp_path):
    repo = tmp_path / "repo"
    repo.mkdir()
    _git(repo, "init", "-q")
    (repo / "a.txt").write_text("1\n")
    _git(repo, "add", "a.txt")
    _git(repo, "commit", "-q", "-m", "one")
    head = _git(repo, "rev-parse", "--short", "HEAD")
    assert R.revision(repo) == head
    (repo / "new.txt").write_text("untracked\n")               # untracked: still clean
    assert R.revision(repo) == head
    for prose in ("docs/x.md", "experiments/results/r.json"):   # results and prose: still clean
        (repo / prose).parent.mkdir(parents=True, exist_ok=True)
        (repo / prose).write_text("1\n")
        _git(repo, "add", prose)
    _git(repo, "commit", "-q", "-m", "two")
    head = _git(repo, "rev-parse", "--short", "HEAD")
    for prose in ("docs/x.md", "experiments/results/r.json"):
        (repo / prose).write_text("2\n")
    assert R.revision(repo) == head
    (repo / "a.txt").write_text("2\n")
    assert R.revision(repo) == head + "+dirty"
    assert R.provenance("c", root=repo)["revision"] == head + "+dirty"
    plain = tmp_path / "plain"
    plain.mkdir()
    assert R.revision(plain) is None
    sub = repo / "sub"                     # a folder inside a checkout is not its top
    sub.mkdir()
    assert R.revision(sub) is None


def test_code_changes_name_the_code_files_two_revisions_differ_in(tmp_path):
    repo = tmp_path / "repo"
    (repo / "lunar_exp").mkdir(parents=True)
    _git(repo, "init", "-q")
    (repo / "lunar_exp" / "a.py").write_text("x = 1\n")
    (repo / "notes.md").write_text("1\n")
    _git(repo, "add", ".")
    _git(repo, "commit", "-q", "-m", "one")
    one = _git(repo, "rev-parse", "--short", "HEAD")
    (repo / "lunar_exp" / "a.py").write_text("x = 1\n\n\n")      # blank lines only
    (repo / "notes.md").write_text("2\n")                           # outside the code paths
    _git(repo, "commit", "-qam", "two")
    two = _git(repo, "rev-parse", "--short", "HEAD")
    assert R.code_changes(one, two, root=repo) == {}
    (repo / "lunar_exp" / "a.py").write_text("x = 2\n")
    _git(repo, "commit", "-qam", "three")
    three = _git(repo, "rev-parse", "--short", "HEAD")
    assert R.code_changes(one, three + "+dirty", root=repo) == {
        "lunar_exp/a.py": [1, 1, "code"]}
    assert R.code_changes(one, "0" * 7, root=repo) is None          # a revision git lacks
    assert R.code_changes(one, None, root=repo) is None


def test_code_changes_tell_prose_from_code(tmp_path):
    repo = tmp_path / "repo"
    (repo / "conf").mkdir(parents=True)
    (repo / "lunar_exp").mkdir()
    _git(repo, "init", "-q")
    (repo / "conf" / "a.yaml").write_text("# old\nk: 1\n")
    (repo / "lunar_exp" / "m.py").write_text('"""Old."""\ndef f():\n    """Old."""\n    return 1\n')
    (repo / "lunar_exp" / "n.py").write_text("y = 1\n")
    _git(repo, "add", ".")
    _git(repo, "commit", "-q", "-m", "one")
    one = _git(repo, "rev-parse", "--short", "HEAD")
    (repo / "conf" / "a.yaml").write_text("# new words\nk: 1   # same value\n")
    (repo / "lunar_exp" / "m.py").write_text(
        '"""New."""\ndef f():  # why\n    """New, longer."""\n    return 1\n')
    (repo / "lunar_exp" / "n.py").write_text("y = 1  # a comment\nz = 2\n")
    (repo / "conf" / "b.yaml").write_text("k: 2\n")
    _git(repo, "add", ".")
    _git(repo, "commit", "-q", "-m", "two")
    two = _git(repo, "rev-parse", "--short", "HEAD")
    kinds = {f: kind for f, (_, _, kind) in R.code_changes(one, two, root=repo).items()}
    assert kinds == {"conf/a.yaml": "comments", "lunar_exp/m.py": "comments",
                     "lunar_exp/n.py": "code", "conf/b.yaml": "new"}
    (repo / "conf" / "a.yaml").write_text("k: 3\n")
    (repo / "conf" / "b.yaml").unlink()
    _git(repo, "commit", "-qam", "three")
    three = _git(repo, "rev-parse", "--short", "HEAD")
    kinds = {f: kind for f, (_, _, kind) in R.code_changes(two, three, root=repo).items()}
    assert kinds == {"conf/a.yaml": "code", "conf/b.yaml": "deleted"}


def test_markdown_and_json_carry_the_record_first():
    prov = {"command": "python -m studies.x", "revision": "abc1234", "date":
            "2026-12-18T01:02:03+00:00", "config_hash": None, "status": "current"}
    text = R.with_markdown_provenance("# The question\n\nbody\n", prov)
    assert text.startswith("<!-- provenance\ncommand: python -m studies.x\nrevision: abc1234\n")
    assert "config_hash: null" in text.split("-->")[0]
    assert "> Made by `python -m studies.x` at revision abc1234, 2026-12-18; status: current." in text
    got, body = R.split_markdown(text)
    assert got == prov and body == "# The question\n\nbody\n"
    again = R.with_markdown_provenance(text, {**prov, "status": "history"})  # replaced, not stacked
    assert again.count("<!-- provenance") == 1 and R.split_markdown(again)[0]["status"] == "history"
    assert R.split_markdown("> a quote\n") == (None, "> a quote\n")
    data = R.with_json_provenance({"a": 1, "provenance": {"old": 1}}, prov)
    assert list(data) == ["provenance", "a"] and data["provenance"] == prov
    with pytest.raises(TypeError):
        R.with_json_provenance([1, 2], prov)


# ------------------------------------------------------------------ the index

def _write(folder: Path, name: str, status: str, question: str, md: bool = True,
           png: bool = False, revision: str = "abc1234") -> None:
    prov = {"command": f"python -m studies.{name}", "revision": revision,
            "date": "2026-12-18T01:02:03+00:00", "config_hash": None, "status": status}
    R.write_json(folder / f"{name}.json", {"n": 1} if md else {"question": question}, prov)
    if md:
        text = f"# {question}\n\n| a |\n|---|\n| 1 |\n"
        if png:
            text += f"\n![curves]({name}.png)\n"
        R.write_markdown(folder / f"{name}.md", text, prov)
    if png:
        (folder / f"{name}.png").write_bytes(b"\x89PNG")


@pytest.fixture
def folder(tmp_path):
    d = tmp_path / "results"
    d.mkdir()
    _write(d, "old", "superseded by new", "Does it land softer?")
    _write(d, "new", "current", "Does it land softer?", png=True, revision="def5678")
    _write(d, "bound", "current", "How soft can it be?", md=False)
    _write(d, "early", "history", "On the earlier model?")
    return d


def test_the_index_has_a_row_per_result_current_first(folder):
    rows = R.index_rows(folder)
    assert [r["name"] for r in rows] == ["bound", "new", "old", "early"]
    new = rows[1]
    assert new["files"] == ["new.json", "new.md", "new.png"]     # the PNG its Markdown shows
    assert new["question"] == "Does it land softer?" and new["revision"] == "def5678"
    assert new["command"] == "python -m studies.new" and new["status"] == "current"
    assert rows[0]["question"] == "How soft can it be?" and rows[0]["files"] == ["bound.json"]
    assert rows[2]["status"] == "superseded by new" and rows[3]["status"] == "history"
    text = R.render_index(folder, title="results")
    lines = text.splitlines()
    assert lines[0] == "# results"
    assert ("| new | Does it land softer? | `python -m studies.new` | def5678 | 2026-12-18 | "
            "current | [json](new.json) [md](new.md) [png](new.png) |") in lines
    assert any(line.startswith("| old |") and "superseded by [new](new.json)" in line
               for line in lines)


def test_a_result_s_parts_are_one_row_with_a_link_to_their_folder(folder):
    """JSON files naming the result they are part of (a study's per-run records) are listed
    with it, as one link to their folder, not as results of their own."""
    prov = {"command": "python -m studies.new", "revision": "def5678",
            "date": "2026-12-18T01:02:03+00:00", "config_hash": None, "status": "current"}
    for run in ("a-s0", "a-s1"):
        R.write_json(folder / "runs" / f"{run}.json", {"question": run,
                                                       "part_of": "../new.json"}, prov)
    R.write_json(folder / "runs" / "stray.json", {"part_of": "../none.json"}, prov)
    rows = {r["name"]: r for r in R.index_rows(folder)}
    assert "runs/a-s0" not in rows and "runs/stray" in rows       # its whole does not exist
    assert rows["runs/stray"]["status"] == "current" and rows["runs/stray"]["provenance"]
    assert rows["runs/stray"]["files"] == ["runs/stray.json"] and not rows["runs/stray"]["parts"]
    assert rows["new"]["parts"] == ["runs/a-s0.json", "runs/a-s1.json"]
    assert rows["new"]["files"] == ["new.json", "new.md", "new.png"]
    assert rows["new"]["question"] == "Does it land softer?"
    assert "[json](new.json) [md](new.md) [png](new.png) [runs/ (2 parts)](runs) |" in \
        R.render_index(folder)


def test_check_fails_on_a_stale_or_missing_index(folder, capsys):
    assert R.main(["--check", "--folders", str(folder)]) == 1              # none yet
    assert R.main(["--folders", str(folder)]) == 0
    assert (folder / "INDEX.md").read_text() == R.render_index(folder)
    assert R.main(["--check", "--folders", str(folder)]) == 0
    _write(folder, "new", "superseded by newer", "Does it land softer?", png=True)
    assert R.main(["--check", "--folders", str(folder)]) == 1              # a status changed
    assert "INDEX.md: out of date" in capsys.readouterr().err
    R.main(["--folders", str(folder)])
    (folder / "extra.json").write_text(json.dumps({"x": 1}))               # a new result
    assert R.main(["--check", "--folders", str(folder)]) == 1
    assert "no provenance" in capsys.readouterr().err


def test_mark_changes_the_status_and_nothing_else(folder, capsys):
    prov = {"command": "python -m studies.new", "revision": "def5678",
            "date": "2026-12-18T01:02:03+00:00", "config_hash": None, "status": "current"}
    one_line = folder / "runs" / "a-s0.json"
    R.write_json(one_line, {"part_of": "../new.json", "x": [1, 2]}, prov, indent=None)
    before = {f: f.read_text() for f in (folder / "new.json", folder / "new.md", one_line)}
    assert R.main(["--mark", "history", str(folder / "new.json"), str(folder / "new.md"),
                   str(folder / "runs"), "--folders", str(folder)]) == 0
    for f, text in before.items():
        after = f.read_text()
        assert R.read_provenance(f) == {**R.read_provenance(f), "status": "history"}
        assert R.read_provenance(f)["revision"] == "def5678"
        undone = after.replace('"history"', '"current"').replace("status: history",
                                                                  "status: current")
        assert undone == text                             # every other byte as it was
    assert len(one_line.read_text().strip().splitlines()) == 1
    assert [r["status"] for r in R.index_rows(folder) if r["name"] == "new"] == ["history"]
    # refused whole, before any change: a status of no kind, a file without a record
    (folder / "bare.json").write_text(json.dumps({"x": 1}))
    with pytest.raises(SystemExit):
        R.main(["--mark", "current", str(folder / "new.json"), str(folder / "bare.json")])
    assert "bare.json: no provenance record to mark" in capsys.readouterr().err
    assert R.read_provenance(folder / "new.json")["status"] == "history"
    with pytest.raises(ValueError, match="status 'stale'"):
        R.mark([folder / "new.json"], "stale")


def test_the_committed_indexes_are_up_to_date():
    folders = [ROOT / f for f in R.FOLDERS]
    stale = R.stale_indexes([f for f in folders if f.is_dir()])
    assert not stale, f"{stale}: out of date; run python -m lunar_exp.results"


def test_every_committed_result_records_its_provenance():
    missing = [f"{f}/{r['name']}" for f in R.FOLDERS if (ROOT / f).is_dir()
               for r in R.index_rows(ROOT / f) if not r["provenance"]]
    assert not missing, f"results without provenance: {missing}"


def test_results_name_revisions_not_development_sessions():
    pattern = re.compile(r"session [0-9]+|session-[0-9]+|issue [0-9]+", re.I)
    hits = [str(p.relative_to(ROOT)) for f in R.FOLDERS for p in (ROOT / f).rglob("*")
            if p.suffix in (".md", ".json") and pattern.search(p.read_text())]
    assert not hits, hits


# ------------------------------------------------------------------ the headline table

def test_the_headline_table_renders_baselines_and_seeds():
    s = lambda v: {"success": v, "median_peak_lin": v, "lin_within": v,     # noqa: E731
                   "median_peak_ang": v, "ang_within": v}
    result = {"scenarios": {"random": 256},
              "baselines": {"random": {"nominal": s(0.5), "impedance": s(0.25)}},
              "learned": {"default": {"random": {"0": s(1.0), "1": s(2.0), "2": s(3.0)}}}}
    lines = R.render_headline(result).splitlines()
    assert lines[0].startswith("| scenario | policy | success |") and len(lines) == 5
    assert lines[2] == "| random (256) | nominal | 0.50 | 0.50 | 0.50 | 0.50 | 0.50 |"
    assert lines[4] == ("| random (256) | default (3 seeds) | " + " | ".join(["2.00 ± 1.00"] * 5)
                        + " |")
    # a headline written when the default run's variant was called "paper" reads the same
    result["learned"] = {"paper": result["learned"]["default"]}
    assert R.render_headline(result).splitlines()[4] == lines[4]


def test_the_readme_headline_table_is_generated_from_the_headline_result():
    readme = (ROOT / "README.md").read_text()
    block = R.readme_block(readme)
    assert block is not None, f"README.md has no {R.HEADLINE_BEGIN} ... {R.HEADLINE_END} markers"
    assert block == R.headline_table(ROOT / R.HEADLINE), (
        "README's headline table differs from the headline result; run "
        "python -m lunar_exp.results --readme")
    if not (ROOT / R.HEADLINE).is_file():                 # a study still running
        assert block.startswith("No current result")
        return
    prov = R.read_provenance(ROOT / R.HEADLINE)
    assert prov is None or prov["status"] == "current" or "not shown" in block


def _headline_report() -> dict:
    """_ablation_report with the headline's other columns (each arm's from its median)."""
    report = _ablation_report()
    for per in report["baselines"]["impedance"].values():
        per.update({"lin_within": 0.1, "median_peak_ang": 7.0, "ang_within": 0.9})
    for per in (p for arm in report["arms"].values() for p in arm.values()):
        for c in ("lin_within", "median_peak_ang", "ang_within"):
            per[c] = per["median_peak_lin"]
    return report


def test_the_headline_is_the_study_s_reference_arm_beside_the_baselines(tmp_path):
    """From an ablation report: the baselines, then `full` as the default run over its
    seeds; a report that is not current shows no numbers."""
    report = _headline_report()
    lines = R.render_study_headline(report).splitlines()
    assert lines[2] == "| random (256) | impedance | 0.99 | 3.04 | 0.10 | 7.00 | 0.90 |"
    assert lines[3] == ("| random (256) | default (2 seeds) | 1.00 ± 0.00 | "
                        + " | ".join(["2.60 ± 0.00"] * 4) + " |")
    assert lines[5].startswith("| tc3 (64) | default (2 seeds) | 1.00 ± 0.00 | 4.20")
    path = tmp_path / "report.json"
    path.write_text(json.dumps(report))
    assert R.headline_table(path) == R.render_study_headline(report)
    path.write_text(json.dumps({**report, "provenance": {"status": "history", "revision": "x"}}))
    assert "not shown" in R.headline_table(path) and "2.60" not in R.headline_table(path)
    assert R.headline_table(tmp_path / "none.json").startswith("No current result")


def test_the_headline_says_the_default_against_the_controller_turned_round():
    """The report's impedance − full interval reads as default − controller under the table,
    with the seed-by-seed count; a report without them adds nothing."""
    report = _headline_report()
    plain = R.render_study_headline(report)
    d = {"diff": 0.4, "low": 0.1, "high": 0.7, "verdict": "worse"}     # controller harder
    report["paired_baselines"] = {"impedance": {"random": {"median_peak_lin": d}}}
    report["against_controller"] = {"met": False, "per_seed": {
        "full-s0": {"random": {"met": True}}, "full-s1": {"random": {"met": False}}}}
    text = R.render_study_headline(report)
    assert text.startswith(plain.rstrip("\n"))
    assert "random -0.40 [-0.70, -0.10] softer" in text
    assert "1 of 2 cells" in text and "not met" in text


def test_the_readme_block_is_rewritten_between_its_markers():
    text = f"intro\n{R.HEADLINE_BEGIN}\nold table\n{R.HEADLINE_END}\nrest\n"
    new = R.with_readme_block(text, "| new |\n")
    assert new == f"intro\n{R.HEADLINE_BEGIN}\n| new |\n{R.HEADLINE_END}\nrest\n"
    assert R.readme_block(new) == "| new |\n"
    with pytest.raises(ValueError):
        R.with_readme_block("no markers\n", "| t |\n")


# ------------------------------------------------------------------ the ablation table

def _ablation_report(status="current"):
    cell = lambda v: {"mean": v, "std": 0.0, "n": 2,                              # noqa: E731
                      "per_seed": {"a-s0": v, "a-s1": v}}
    metrics = lambda v: {"success": cell(1.0), "median_peak_lin": cell(v),              # noqa: E731
                         "median_peak_ang": cell(2 * v)}
    return {"provenance": {"status": status, "revision": "abc1234"},
            "study": {"episodes": {"random": 256, "tc3": 64}}, "reference": "full",
            "baselines": {"impedance": {sc: {"success": 0.99, "median_peak_lin": 3.04}
                                        for sc in ("random", "tc3")}},
            "arms": {"full": {"random": metrics(2.6), "tc3": metrics(4.2)},
                     "no_peak": {"random": metrics(2.9), "tc3": metrics(4.5)}},
            "paired": {"no_peak": {sc: {"success": {"verdict": "not separable"},
                                        "median_peak_lin": {"verdict": "worse"}}
                                   for sc in ("random", "tc3")}},
            "missing": []}


def test_the_ablation_table_renders_the_arms_against_the_reference(tmp_path):
    lines = R.render_ablation(_ablation_report()).splitlines()
    assert lines[0] == ("| policy | seeds | success (random) | median peak lin, random (m/s^2) | "
                        "median peak lin, tc3 (m/s^2) | median peak ang, random (rad/s^2) |")
    assert lines[2] == ("| full (reference) | 2 | 1.00 ± 0.00 | 2.60 ± 0.00 | 4.20 ± 0.00 | "
                        "5.20 ± 0.00 |")
    assert lines[3] == ("| no_peak | 2 | 1.00 ± 0.00 (not separable) | 2.90 ± 0.00 (worse) | "
                        "4.50 ± 0.00 (worse) | 5.80 ± 0.00 |")
    assert len(lines) == 4                                 # the baselines are the headline's
    runs = {n: {} for n in ("full-s0", "full-s1", "no_peak-s0", "no_peak-s1", "no_peak-s2")}
    unfinished = {**_ablation_report(), "missing": ["no_peak-s2"], "runs": runs}
    assert R.render_ablation(unfinished).splitlines()[-1] == \
        "Incomplete: 1 of 5 runs not finished (no_peak-s2)."
    many = {**unfinished, "missing": sorted(runs)[1:]}
    assert R.render_ablation(many).splitlines()[-1] == \
        "Incomplete: 4 of 5 runs not finished (the report lists them)."


def test_without_a_current_ablation_report_the_table_says_so(tmp_path):
    """No stale numbers: a missing report, or one that is not current, is named, not shown."""
    missing = R.ablation_table(tmp_path / "report.json")
    assert missing.startswith("No current result: `python -m experiments.ablation` writes")
    (tmp_path / "report.json").write_text(json.dumps(_ablation_report("history")))
    old = R.ablation_table(tmp_path / "report.json")
    assert "is history (revision abc1234): not shown" in old and "2.60" not in old
    (tmp_path / "report.json").write_text(json.dumps(_ablation_report()))
    assert R.ablation_table(tmp_path / "report.json") == R.render_ablation(_ablation_report())


def test_the_readme_ablation_table_is_generated_from_the_ablation_report():
    block = R.readme_block((ROOT / "README.md").read_text(), R.ABLATION_BEGIN, R.ABLATION_END)
    assert block is not None, f"README.md has no {R.ABLATION_BEGIN} ... {R.ABLATION_END} markers"
    assert block == R.ablation_table(ROOT / R.ABLATION), (
        "README's ablation table differs from the ablation report; run "
        "python -m lunar_exp.results --readme")


def test_check_finds_a_stale_readme_ablation_table(tmp_path, monkeypatch, capsys):
    readme = tmp_path / "README.md"
    text = (ROOT / "README.md").read_text()
    readme.write_text(R.with_readme_block(text, "| stale |\n", R.ABLATION_BEGIN, R.ABLATION_END))
    monkeypatch.setattr(R, "ROOT", tmp_path)
    args = ["--folders", str(tmp_path), "--headline", str(ROOT / R.HEADLINE),
            "--ablation", str(tmp_path / "none.json")]
    R.main(args)                                           # the folder's INDEX.md
    assert R.main(["--check", "--readme", *args]) == 1
    assert "README.md: out of date" in capsys.readouterr().err
    assert R.main(["--readme", *args]) == 0
    assert R.main(["--check", "--readme", *args]) == 0
    assert R.readme_block(readme.read_text(), R.ABLATION_BEGIN, R.ABLATION_END) == \
        R.ablation_table(tmp_path / "none.json")
