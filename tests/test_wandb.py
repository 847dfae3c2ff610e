"""What wandb receives: read back from the offline run's own record file (no server), so the
dashboard's grouping is checked where it is made."""
from pathlib import Path

from lunar_exp.config import compose
from lunar_exp.rl.logger import RunLogger, condition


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


def run_record(run_dir: Path):
    from wandb.proto import wandb_internal_pb2 as pb

    f = next((run_dir / "wandb").glob("offline-run-*/run-*.wandb"))
    for data in wandb_records(f):
        rec = pb.Record()
        rec.ParseFromString(data)
        if rec.WhichOneof("record_type") == "run":
            return rec.run
    raise AssertionError(f"{f}: no run record")


def test_a_run_is_named_grouped_and_tagged_by_its_condition(tmp_path, monkeypatch):
    monkeypatch.setenv("WANDB_SILENT", "true")
    overrides = ["variant=world_frame", "env.slope=4", "seed=2"]
    cfg = compose(["wandb.mode=offline", *overrides])
    log = RunLogger(cfg, tmp_path, choices={"variant": "world_frame", "reward": "peak_led"},
                    group="study", overrides=overrides)
    log.log({"eval/return": 1.0}, step=1)
    log.close()
    run = run_record(tmp_path)
    assert run.run_group == "study"
    assert run.job_type == "env.slope=4 variant=world_frame" == condition(overrides)
    assert run.display_name == "env.slope=4 variant=world_frame-s2"
    assert {"variant=world_frame", "env.slope=4", "seed=2", "reward=peak_led"} <= set(run.tags)


def test_the_condition_leaves_out_the_seed_and_bookkeeping():
    assert condition([]) == "default"
    assert condition(["seed=1", "threads=1", "hydra.run.dir=x", "wandb.mode=offline"]) == "default"
    assert condition(["reward=no_peak", "seed=0"]) == condition(["seed=1", "reward=no_peak"])
