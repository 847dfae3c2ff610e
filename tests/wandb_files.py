"""What wandb wrote, read back from an offline run's own files (no server): the records of
its .wandb file and the tables it saved (test_wandb, test_ablation_study)."""
import json
import time
from pathlib import Path


def wandb_records(path: Path) -> list[bytes]:
    """The records of a .wandb file: a 7-byte header, then LevelDB-log blocks of 32 KiB, each
    record a 7-byte header (crc32, little-endian length, type: 1 full, 2 first, 3 middle,
    4 last) and its bytes."""
    data, block, pos, out, part = path.read_bytes(), 32768, 7, [], b""
    while pos + 7 <= len(data):
        left = block - pos % block
        if left < 7:                                  # a block's zero tail
            pos += left
            continue
        length, kind = int.from_bytes(data[pos + 4:pos + 6], "little"), data[pos + 6]
        if kind == 0 and length == 0:
            pos += left
            continue
        payload, pos = data[pos + 7:pos + 7 + length], pos + 7 + length
        if kind == 1:
            out.append(payload)
        elif kind == 2:
            part = payload
        elif kind == 3:
            part += payload
        elif kind == 4:
            out.append(part + payload)
    return out


def offline_runs(run_dir: Path) -> list[Path]:
    """The offline runs wandb wrote under run_dir/wandb, oldest first."""
    return sorted((Path(run_dir) / "wandb").glob("offline-run-*"))


def records(offline: Path, kind: str, timeout: float = 60.0) -> list:
    """The records of one type ("run", "history", ...) of an offline run, once the run's
    exit record is in its file: wandb's service writes the file on its own, and may still be
    writing it when run.finish() has returned."""
    from wandb.proto import wandb_internal_pb2 as pb

    deadline = time.time() + timeout
    while True:
        recs = []
        try:
            for data in wandb_records(next(Path(offline).glob("run-*.wandb"))):
                rec = pb.Record()
                rec.ParseFromString(data)
                recs.append(rec)
        except Exception:  # noqa: BLE001 - a record being written: read again
            recs = []
        done = any(r.WhichOneof("record_type") == "exit" for r in recs)
        if done or time.time() > deadline:
            return [getattr(r, kind) for r in recs if r.WhichOneof("record_type") == kind]
        time.sleep(0.2)


def run_record(run_dir: Path):
    """The run record (group, name, job_type, tags) of run_dir's first offline run."""
    found = records(offline_runs(run_dir)[0], "run")
    assert found, f"{run_dir}: no run record"
    return found[0]


def logged_table(offline: Path, key: str) -> dict:
    """The wandb.Table logged under `key` ({"columns", "data"}): its history entry (flattened
    into nested keys: key/_type, key/path, ...) names the file it saved."""
    for h in records(offline, "history"):
        ref = {item.nested_key[1]: json.loads(item.value_json) for item in h.item
               if len(item.nested_key) == 2 and item.nested_key[0] == key}
        if ref:
            assert ref["_type"] == "table-file", ref
            return json.loads((Path(offline) / "files" / ref["path"]).read_text())
    raise AssertionError(f"{offline}: no table {key!r} logged")
