"""The Python package against the command line and against the files it writes.

Each comparison is with an independent source: the `laservs` binary's own report for the same
config and seed, a config file edited by hand, the committed report's summary.json read with
the json module, the trial table read with pyarrow.
"""

import _thread
import json
import subprocess
import sys
import threading
from pathlib import Path

import pyarrow.parquet as pq
import pytest

import laservs


def cli_run(binary: Path, config: Path, out: Path, *extra: str) -> None:
    done = subprocess.run(
        [str(binary), "run", str(config), "--out", str(out), "--quiet", *extra],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr


def without_run(summary: dict) -> dict:
    """The summary but what depends on the machine (timings, threads)."""
    return {k: v for k, v in summary.items() if k != "run"}


def test_the_table_has_the_bytes_of_the_cli_for_a_config_file(binary, small, tmp_path):
    cli_run(binary, small, tmp_path / "cli", "--trials", "30", "--seed", "5")
    report = laservs.run(small, trials=30, seed=5, out=tmp_path / "py", progress=False)
    assert report.dir == (tmp_path / "py").resolve()
    cli = (tmp_path / "cli" / "trials.parquet").read_bytes()
    assert (report.dir / "trials.parquet").read_bytes() == cli
    with open(tmp_path / "cli" / "summary.json") as f:
        assert without_run(report.summary) == without_run(json.load(f))


def test_a_discrepancy_in_the_table_is_seen(binary, small, tmp_path):
    # The comparison above could not pass by accident: another seed gives other bytes.
    cli_run(binary, small, tmp_path / "cli", "--trials", "30", "--seed", "5")
    report = laservs.run(small, trials=30, seed=6, out=tmp_path / "py", progress=False)
    cli = (tmp_path / "cli" / "trials.parquet").read_bytes()
    assert (report.dir / "trials.parquet").read_bytes() != cli


def test_set_equals_editing_the_file(small, tmp_path):
    edited = tmp_path / "edited.toml"
    text = small.read_text()
    rotation = "camera_rotation_deg = { uniform = [0.0, 3.0] }"
    assert rotation in text
    edited.write_text(text.replace(rotation, "camera_rotation_deg = 4.5"))
    by_set = laservs.run(
        small, set={"perturb.camera_rotation_deg": 4.5}, out=tmp_path / "set", progress=False
    )
    by_file = laservs.run(edited, out=tmp_path / "file", progress=False)
    assert by_set.summary["edits"] == ["--set perturb.camera_rotation_deg=4.5"]
    assert by_set.trials.equals(by_file.trials)
    assert by_set.summary["points"] == by_file.summary["points"]
    # And the edit changed something: the rows differ from the unedited config's.
    plain = laservs.run(small, out=tmp_path / "plain", progress=False)
    assert not plain.trials.equals(by_set.trials)


def test_a_dict_or_text_config_runs_the_same_rows_and_says_it_came_inline(small, tmp_path):
    tomllib = pytest.importorskip("tomllib")  # Python 3.11 and later
    text = small.read_text()
    as_dict = tomllib.loads(text)
    from_file = laservs.run(small, out=tmp_path / "file", progress=False)
    from_dict = laservs.run(as_dict, out=tmp_path / "dict", progress=False)
    from_text = laservs.run(text, out=tmp_path / "text", progress=False)
    assert from_dict.trials.equals(from_file.trials)
    assert from_text.trials.equals(from_file.trials)
    assert from_dict.summary["config_inline"] is True
    assert from_text.summary["config_inline"] is True
    assert "config_inline" not in from_file.summary
    # The text's hash is the file's: the same bytes.
    assert from_text.summary["config_hash"] == from_file.summary["config_hash"]


def test_a_bad_config_raises_config_error_naming_key_line_and_file(small, tmp_path):
    with pytest.raises(laservs.ConfigError) as caught:
        laservs.run(small, set={"sim.gain": -1}, out=tmp_path / "bad", progress=False)
    e = caught.value
    assert isinstance(e, ValueError)
    assert e.key == "sim.gain"
    assert e.file == str(small)
    assert e.line is not None
    assert "outside" in e.reason
    assert str(e).startswith(f"{small}: line {e.line}: `sim.gain`")
    assert not (tmp_path / "bad").exists(), "refused before any work"


def test_a_bad_key_in_a_dict_names_the_key_and_no_file(tmp_path, small):
    tomllib = pytest.importorskip("tomllib")
    config = tomllib.loads(small.read_text())
    config["surface"]["radius"] = -3.0
    with pytest.raises(laservs.ConfigError) as caught:
        laservs.run(config, out=tmp_path / "bad", progress=False)
    assert caught.value.key == "surface.radius"
    assert caught.value.file is None
    assert caught.value.line is not None


def test_the_cli_refuses_the_same_config_with_the_same_message(binary, small, tmp_path):
    done = subprocess.run(
        [str(binary), "run", str(small), "--set", "sim.gain=-1", "--out", str(tmp_path / "c")],
        capture_output=True,
        text=True,
    )
    with pytest.raises(laservs.ConfigError) as caught:
        laservs.run(small, set={"sim.gain": -1}, out=tmp_path / "p", progress=False)
    assert done.returncode != 0
    assert done.stderr.strip() == f"error: {caught.value}"


def test_other_errors_are_not_config_errors(small, tmp_path):
    with pytest.raises(ValueError, match="backend `tpu`"):
        laservs.run(small, backend="tpu", out=tmp_path / "x", progress=False)
    with pytest.raises(FileNotFoundError, match="missing.toml"):
        laservs.run(tmp_path / "missing.toml", out=tmp_path / "y", progress=False)
    with pytest.raises(TypeError):
        laservs.run(42)


def test_load_of_the_committed_report(root):
    report = laservs.load(root / "reports" / "rotation_sweep")
    with open(root / "reports" / "rotation_sweep" / "summary.json") as f:
        assert report.summary == json.load(f)
    table = pq.read_table(root / "reports" / "rotation_sweep" / "trials.parquet")
    assert report.trials.equals(table)
    laws = report.summary["controllers"]
    assert table.num_rows == report.summary["trials"] * len(laws) * len(report.summary["points"])
    verdict = report.verdict(0)
    assert [r["law"] for r in verdict["ranking"]] != []
    assert set(r["law"] for r in verdict["ranking"]) == set(laws)
    with pytest.raises(IndexError):
        report.verdict(len(report.summary["points"]))


def test_load_of_a_directory_that_is_no_report(tmp_path):
    with pytest.raises((OSError, RuntimeError), match=str(tmp_path)):
        laservs.load(tmp_path)


def test_keys_list_the_registry():
    keys = {k["name"]: k for k in laservs.keys()}
    rotation = keys["perturb.camera_rotation_deg"]
    assert rotation["unit"] == "deg"
    assert rotation["per_camera"] is True
    assert rotation["direction"] == "error"
    assert keys["sim.steps"]["integer"] is True
    assert keys["sim.steps"]["low"] == 1.0 and keys["sim.steps"]["low_included"]
    assert keys["sim.gain"]["low"] == 0.0 and not keys["sim.gain"]["low_included"]
    assert keys["sim.gain"]["high"] is None


def test_replay_gives_the_tables_metrics_for_a_trial(small, tmp_path):
    report = laservs.run(small, out=tmp_path / "r", progress=False)
    rows = report.trials.to_pylist()
    row = next(r for r in rows if r["trial"] == 7 and r["controller"] == "epipolar")
    again = laservs.replay(report.dir, 7, "epipolar", backend="cpu")
    assert again["metrics"]["final_error_px"] == row["final_error_px"]
    assert again["metrics"]["converged"] == row["converged"]
    with pytest.raises(RuntimeError, match="unknown controller `nope`"):
        laservs.replay(report.dir, 7, "nope")


def test_simulate_runs_each_law_once(small):
    done = laservs.simulate(small)
    assert list(done["controllers"]) == ["standard", "alternate", "epipolar", "trifocal"]
    trajectory = done["controllers"]["standard"]["trajectory"]
    assert len(trajectory) > 1
    assert done["controllers"]["standard"]["metrics"]["converged"] in (True, False)


def test_ctrl_c_stops_within_a_batch_and_resume_gives_the_whole_report(small, tmp_path):
    # Three blocks of trials (4096 each on the CPU), short trials.
    size = {"trials": 9000, "set": {"sim.steps": 100}, "backend": "cpu", "progress": False}
    whole = laservs.run(small, out=tmp_path / "whole", **size)
    out = tmp_path / "stopped"
    seen = []

    def interrupt_once(phase, done, total):
        # Ctrl-C as the interpreter receives it, once the first block has run.
        if phase == "trials" and done > 0 and not seen:
            seen.append((done, total))
            _thread.interrupt_main()

    options = {"trials": 9000, "seed": None, "out": str(out), "backend": "cpu",
               "resume": False, "force": False}
    with pytest.raises(KeyboardInterrupt, match="resume"):
        laservs._native.run(str(small), None, str(tmp_path), ["sim.steps=100"], options,
                            interrupt_once)
    assert seen and seen[0][0] < seen[0][1] == 9000
    assert not (out / "summary.json").exists(), "no half report"
    assert (out / "progress").is_dir()
    resumed = laservs.run(small, out=out, resume=True, **size)
    assert (resumed.dir / "trials.parquet").read_bytes() == (
        whole.dir / "trials.parquet"
    ).read_bytes()


def test_the_gil_is_released_while_trials_run(small, tmp_path):
    ticks = []
    running = threading.Event()

    def count():
        running.wait()
        while running.is_set():
            ticks.append(1)

    counter = threading.Thread(target=count)
    counter.start()
    running.set()
    try:
        laservs.run(small, trials=300, out=tmp_path / "g", progress=False)
    finally:
        running.clear()
        counter.join()
    # Under a held GIL the counter would run only between Python's switch intervals.
    assert len(ticks) > 10_000


def test_progress_without_tqdm_is_a_plain_line(small, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "tqdm.auto", None)
    laservs.run(small, trials=200, out=tmp_path / "p", progress=True)
    err = capsys.readouterr().err
    assert "laservs: statistics" in err
    assert "\x1b[" not in err, "no terminal bar in a notebook's stream"


def test_progress_with_tqdm_counts_the_trials(small, tmp_path, monkeypatch):
    tqdm_auto = pytest.importorskip("tqdm.auto")
    bars = []

    class Recording(tqdm_auto.tqdm):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            bars.append(self)

    monkeypatch.setattr(tqdm_auto, "tqdm", Recording)
    laservs.run(small, trials=200, out=tmp_path / "t", progress=True)
    if bars:  # a run shorter than one poll draws no bar
        assert bars[0].total == 200 * 1
        assert bars[0].n <= bars[0].total
