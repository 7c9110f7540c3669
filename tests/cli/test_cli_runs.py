"""Runs as CleanRL and rl-zoo users expect: no silent overwrite, --config with overrides, run records, videos."""

import json
import shutil
import subprocess
from pathlib import Path

import pytest

import coilbot
from coilbot.cli import main
from coilbot.deep.checkpoint import resolve

SMALL = ["--env", "coilbot/Lattice-v0", "--board", "2", "--steps", "600", "--eval-every", "300", "--no-progress",
         "--json"]


def _train(capsys, out, *extra):
    rc = main(["train-dqn", "--out", str(out), *SMALL, *extra])
    captured = capsys.readouterr()
    return rc, captured


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "a"
    assert main(["train-dqn", "--out", str(out), *SMALL]) == 0
    return out


def test_an_existing_run_is_refused_unless_resume_or_overwrite(first_run, tmp_path, capsys):
    out = tmp_path / "a"
    shutil.copytree(first_run, out)
    model = (resolve(out) / "model.safetensors").read_bytes()
    rc, cap = _train(capsys, out)
    assert rc == 2 and cap.out == "" and cap.err.count("\n") == 1
    assert "already holds files (a run?); add --resume to continue it, --overwrite to replace it" in cap.err
    assert (resolve(out) / "model.safetensors").read_bytes() == model  # untouched
    rc, cap = _train(capsys, out, "--resume", "--overwrite")
    assert rc == 2 and "give --resume (continue the run in --out) or --overwrite (replace it), not both" in cap.err
    # --overwrite replaces the run: the same seed and recipe give the same network again, one session recorded.
    (out / "stale.txt").write_text("from the old run")
    rc, cap = _train(capsys, out, "--overwrite")
    assert rc == 0 and (resolve(out) / "model.safetensors").read_bytes() == model and not (out / "stale.txt").exists()
    sessions = json.loads((out / "run.json").read_text())["sessions"]
    assert [s["mode"] for s in sessions] == ["overwrite"]
    # A directory that is not a run is never cleared.
    other = tmp_path / "notes"
    other.mkdir()
    (other / "keep.txt").write_text("mine")
    rc, cap = _train(capsys, other, "--overwrite")
    assert rc == 2 and "has no 'checkpoint' or config.json; remove it yourself" in cap.err
    assert (other / "keep.txt").exists()
    rc, cap = _train(capsys, tmp_path / "empty", "--resume")
    assert rc == 2 and "--resume needs a run in" in cap.err


def test_config_file_with_flags_overrides_exactly_those_fields(first_run, tmp_path, capsys):
    base = json.loads((resolve(first_run) / "config.json").read_text())["config"]
    out = tmp_path / "b"
    assert main(["train-dqn", "--config", str(resolve(first_run) / "config.json"), "--out", str(out), "--lr", "0.001",
                 "--gamma", "0.95", "--batch-size", "16", "--buffer-size", "500", "--steps", "400", "--seed", "3",
                 "--start", "3,3", "--no-progress", "--json"]) == 0
    capsys.readouterr()
    cfg = json.loads((resolve(out) / "config.json").read_text())["config"]
    changed = {k for k in cfg if cfg[k] != base[k]}
    assert changed == {"lr", "gamma", "batch_size", "buffer_size", "total_steps", "seed", "env_kwargs"}
    assert (cfg["lr"], cfg["gamma"], cfg["batch_size"], cfg["buffer_size"]) == (0.001, 0.95, 16, 500)
    assert cfg["total_steps"] == 400 and cfg["seed"] == 3
    assert cfg["env_kwargs"] == {**base["env_kwargs"], "start": [3, 3]}
    # A variant given with --config re-applies that variant's fields over the file's.
    out = tmp_path / "c"
    assert main(["train-dqn", "--config", str(resolve(first_run) / "config.json"), "--out", str(out),
                 "--variant", "paper",
                 "--steps", "200", "--no-progress", "--json"]) == 0
    capsys.readouterr()
    cfg = json.loads((resolve(out) / "config.json").read_text())["config"]
    assert (cfg["variant"], cfg["double"], cfg["optimizer"], cfg["lr"]) == ("paper", False, "rmsprop", 2.5e-4)
    assert cfg["eval_every"] == base["eval_every"]


def test_each_run_directory_records_what_made_it(first_run, tmp_path, capsys):
    (record,) = json.loads((first_run / "run.json").read_text())["sessions"]
    assert record["coilbot_version"] == coilbot.__version__
    assert record["command"] == ["coilbot", "train-dqn", "--out", str(first_run), *SMALL]
    assert record["seeds"] == [0] and record["mode"] == "new" and record["total_steps"] == 600
    src = Path(coilbot.__file__).parent
    head = subprocess.run(["git", "-C", str(src), "rev-parse", "HEAD"], capture_output=True, text=True)
    if head.returncode == 0:  # a git checkout: the commit of the code that ran
        assert record["git"]["commit"] == head.stdout.strip() and isinstance(record["git"]["dirty"], bool)
    else:
        assert record["git"] is None
    # Resuming appends its own session.
    out = tmp_path / "r"
    assert main(["train-dqn", "--out", str(out), *SMALL]) == 0
    assert main(["train-dqn", "--out", str(out), *SMALL, "--steps", "700", "--resume"]) == 0
    capsys.readouterr()
    sessions = json.loads((out / "run.json").read_text())["sessions"]
    assert [s["mode"] for s in sessions] == ["new", "resume"] and sessions[1]["total_steps"] == 700


def test_reproduce_records_results_run_json(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path), "--only", "planning", "--quick", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    rec = json.loads((tmp_path / "run.json").read_text())
    assert rec["mode"] == "quick" and rec["full_retrain"] is False and rec["steps"] == ["planning"]
    assert rec["command"][:2] == ["coilbot", "reproduce"] and rec["finished"] is True
    assert rec["coilbot_version"] == coilbot.__version__ and rec["results"] == doc["steps"]
    assert rec["seeds_by_step"] == {}  # planning is exact: no seeds


def test_tensorboard_is_an_option_with_a_one_line_message_when_missing(tmp_path, capsys, monkeypatch):
    pytest.importorskip("tensorboard", reason="the event-file half of this test needs tensorboard installed")
    out = tmp_path / "tb"
    rc, cap = _train(capsys, out, "--tensorboard")
    assert rc == 0 and list((out / "tb").glob("events.out.tfevents.*"))
    rc, cap = _train(capsys, tmp_path / "plain")
    assert rc == 0 and not (tmp_path / "plain" / "tb").exists()  # off unless asked for
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "tensorboard" else real(name, *a))
    rc, cap = _train(capsys, tmp_path / "none", "--tensorboard")
    assert rc == 2 and cap.err.count("\n") == 1 and "pip install tensorboard" in cap.err
    assert not (tmp_path / "none").exists()


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_evaluate_records_its_first_episodes_as_video(first_run, tmp_path, capsys, suffix):
    video = tmp_path / f"eval{suffix}"
    assert main(["evaluate", str(first_run), "--episodes", "5", "--seed", "7", "--video", str(video),
                 "--video-episodes", "2", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["video"] == str(video) and res["episodes"] == 5
    # Each recorded episode shows its reset frame and one frame per step; the greedy episodes are short.
    assert 2 * 2 <= res["video_frames"] <= 2 * 101
    if suffix == ".gif":
        from PIL import Image, ImageSequence

        # Pillow merges repeated frames into one longer frame: the total time counts them all (4 fps).
        with Image.open(video) as im:
            total_ms = sum(frame.info["duration"] for frame in ImageSequence.Iterator(im))
            assert total_ms == 250 * res["video_frames"] and im.size == (112 * 4, 112 * 4)
    else:
        import cv2

        cap = cv2.VideoCapture(str(video))
        assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == res["video_frames"]
        cap.release()
    assert main(["evaluate", str(first_run), "--video", str(tmp_path / "x.avi")]) == 2
    assert "--video must name a .gif or .mp4 file" in capsys.readouterr().err
